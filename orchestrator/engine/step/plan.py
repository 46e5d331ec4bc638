"""The step plan: what is read, copied, converted and manipulated at a communication point.

Built once per run from the checked links of a :class:`~.system.System`. A coupling algorithm
(:mod:`.algorithms`) decides which inputs of an instance are set *early* (before its outputs
are read: sources already evaluated at this point) and which *late* (after every output of the
point is read); the plan holds both as :class:`InputBatch` es, one FMI set call each.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from math import isfinite
from typing import Any, NoReturn

from ..errors import Diverged
from ..load.fmu import FmuInstance, RealBatch, TypedBatch


@dataclass(eq=False)
class Copy:
    """dst[j] = src[i]"""

    j: int
    src: Any  # a buffer of values (a ctypes array or a list)
    i: int


@dataclass(eq=False)
class Converted:
    """dst[j] = a src[i] + b (a unit conversion)."""

    j: int
    src: Any
    i: int
    a: float
    b: float


@dataclass(eq=False)
class Manipulated:
    """dst[j] = manipulator(t, value): ``value`` is src[i], or ``base`` for an unconnected input."""

    j: int
    src: Any | None
    i: int | None
    base: float
    manipulator: Callable[[float, float], float]


class InputBatch:
    """Inputs of one instance written in one FMI call, with where each value comes from."""

    def __init__(
        self,
        batch: RealBatch | TypedBatch,
        copies: list[Copy],
        converted: list[Converted],
        manipulated: list[Manipulated],
    ):
        self.batch = batch
        # flat tuples (read by the compiled loop too): this runs for every batch at every point
        #: (j, src, i) of each :class:`Copy`
        self.copies = [(c.j, c.src, c.i) for c in copies]
        #: (j, src, i, a, b) of each :class:`Converted`
        self.converted = [(c.j, c.src, c.i, c.a, c.b) for c in converted]
        #: (j, src, i, base, manipulator) of each :class:`Manipulated`
        self.manipulated = [(m.j, m.src, m.i, m.base, m.manipulator) for m in manipulated]
        self._dst, self._write = batch.values, batch.set

    def apply(self, t: float) -> None:
        """Fill the batch from its sources (and manipulators) at time ``t`` and write it."""
        dst = self._dst
        for j, src, i in self.copies:
            dst[j] = src[i]
        for j, src, i, a, b in self.converted:
            dst[j] = a * src[i] + b
        for j, src, si, base, m in self.manipulated:
            dst[j] = m(t, src[si] if src is not None else base)
        self._write()


class InstancePlan:
    """One instance at a communication point: set inputs, read outputs, step."""

    def __init__(
        self,
        fmu: FmuInstance,
        outputs: RealBatch,
        typed_outputs: TypedBatch,
        multiple: int,
        early: list[InputBatch],
        late: list[InputBatch],
    ):
        self.name = fmu.name
        self.fmu = fmu
        self.multiple = multiple
        self.early, self.late = early, late
        self.outputs, self.typed_outputs = outputs, typed_outputs
        self.do_step = fmu.do_step
        self._get = outputs.get
        self._tget = typed_outputs.get if typed_outputs.n else None

    def set_early(self, t: float) -> None:
        for b in self.early:
            b.apply(t)

    def set_late(self, t: float) -> None:
        for b in self.late:
            b.apply(t)

    def read(self, t: float) -> None:
        """Read the outputs into their buffers; raise :class:`Diverged` on a non-finite double."""
        vals = self._get()
        if not isfinite(sum(vals[:])):  # a slice converts in C, 5x faster than iterating
            self.check_finite(t)
        if self._tget is not None:
            self._tget()

    def check_finite(self, t: float) -> NoReturn:
        """Raise :class:`Diverged` naming the outputs in the buffer that are not finite (their sum was not)."""
        bad = [n for n, x in zip(self.outputs.names, self.outputs.values) if not isfinite(x)]
        raise Diverged(f"{self.name} output(s) {', '.join(bad)} not finite at t = {t:.9g} s")


@dataclass
class StepPlan:
    """Every instance in evaluation (feedthrough) order, and the algebraic loops among them."""

    instances: list[InstancePlan]
    loops: list[list[int]]  # indices into ``instances``, members in evaluation order
    loop_tolerance: float
    loop_max_iterations: int
