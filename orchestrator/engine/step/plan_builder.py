"""Building the step plan of a run (:mod:`.plan`) from the checked system and the run file.

For every instance in evaluation order: which of its inputs are connected, manipulated by run
events or driven by an input table; the coupling algorithm's split of them into *early* and
*late* inputs; one :class:`~.plan.InputBatch` per phase and value type (doubles, then the
others), each input a copy, a unit conversion or a manipulation of its source.
"""

from __future__ import annotations

from ..config.input_table import TableInput
from ..config.runfile import Event, RunConfig
from ..load.fmu import RealBatch, TypedBatch
from ..load.system import Link, System
from .events import InputManipulator
from .plan import Converted, Copy, InputBatch, InstancePlan, Manipulated, StepPlan


class _Builder:
    """The pieces the plan of one run is made of, and the plan (:meth:`plan`)."""

    def __init__(
        self,
        system: System,
        out: dict[str, RealBatch],
        out_typed: dict[str, TypedBatch],
        tables: dict[tuple[str, str], TableInput],
        cfg: RunConfig,
        algorithm,
    ):
        self.system, self.inst = system, system.instances
        self.out, self.out_typed, self.tables, self.cfg, self.algorithm = out, out_typed, tables, cfg, algorithm
        self.pos = {n: i for i, n in enumerate(system.order)}
        self.src_of: dict[tuple[str, str], Link] = {(lk.dst, lk.dst_var): lk for lk in system.links}
        self.manip: dict[tuple[str, str], list[Event]] = {}
        for e in cfg.events:
            if e.kind != "parameter":
                self.manip.setdefault((e.instance, e.variable), []).append(e)
        self.eps = cfg.step * 1e-3

    def source(self, link: Link) -> tuple[object, int]:
        """(buffer, index) of a link's source output."""
        out = self.out if self.inst[link.src].var(link.src_var).is_double else self.out_typed
        return out[link.src].values, out[link.src].names.index(link.src_var)

    def inputs(self, n: str) -> list[str]:
        """Instance ``n``'s inputs the plan sets: connected, then manipulated, then table-driven."""
        return (
            [v for (d, v) in self.src_of if d == n]
            + [v for (d, v) in self.manip if d == n and (d, v) not in self.src_of]
            + [v for (d, v) in self.tables if d == n]
        )

    def phases(self, n: str) -> tuple[list[str], list[str]]:
        """(early, late) inputs of instance ``n`` as the coupling algorithm splits them."""
        ft = not all(d is not None and not d for d in self.inst[n].feedthrough.values())
        early: list[str] = []
        late: list[str] = []
        for v in self.inputs(n):
            link = self.src_of.get((n, v))
            src = self.pos[link.src] if link else -1
            (early if self.algorithm.early(src, self.pos[n], ft) else late).append(v)
        return early, late

    def batch(self, n: str, names: list[str]) -> InputBatch:
        """One FMI set call of instance ``n``'s ``names`` (one value type), each with its source."""
        batch = self.inst[n].batch(names)
        copies, converted, manipulated = [], [], []
        for j, v in enumerate(batch.names):
            link = self.src_of.get((n, v))
            src, si = self.source(link) if link is not None else (None, None)
            if (n, v) in self.tables:
                manipulated.append(Manipulated(j, None, None, 0.0, self.tables[(n, v)]))
            elif (n, v) in self.manip:
                base = 0.0 if link is not None else float(self.inst[n].get_value(v))
                manipulated.append(Manipulated(j, src, si, base, InputManipulator(self.manip[(n, v)], self.eps)))
            else:  # (every other input the plan sets is connected)
                assert link is not None and si is not None
                if link.scale is not None:
                    converted.append(Converted(j, src, si, *link.scale))
                else:
                    copies.append(Copy(j, src, si))
        return InputBatch(batch, copies, converted, manipulated)

    def batches(self, n: str, names: list[str]) -> list[InputBatch]:
        """The batches of one phase: the doubles, then every other type."""
        fmu = self.inst[n]
        doubles = [v for v in names if fmu.var(v).is_double]
        others = [v for v in names if not fmu.var(v).is_double]
        return [self.batch(n, group) for group in (doubles, others) if group]

    def plan(self, mult: dict[str, int]) -> StepPlan:
        plans = []
        for n in self.system.order:
            early, late = self.phases(n)
            plans.append(
                InstancePlan(
                    self.inst[n], self.out[n], self.out_typed[n], mult[n], self.batches(n, early), self.batches(n, late)
                )
            )
        loops = [[self.pos[m] for m in lp] for lp in self.system.loops] if self.cfg.coupling != "jacobi" else []
        return StepPlan(plans, loops, self.cfg.loop_tolerance, self.cfg.loop_max_iterations)


def build_plan(
    system: System,
    out: dict[str, RealBatch],
    out_typed: dict[str, TypedBatch],
    mult: dict[str, int],
    tables: dict[tuple[str, str], TableInput],
    cfg: RunConfig,
    algorithm,
) -> StepPlan:
    """The step plan of a run (input batches per instance, split early/late by ``algorithm``,
    and the algebraic loops), set up in ``algorithm``.

    ``out``/``out_typed``: each instance's output buffers (doubles / other types), the sources of
    the links; ``mult``: each instance's step multiple; ``tables``: the inputs input tables drive.
    """
    plan = _Builder(system, out, out_typed, tables, cfg, algorithm).plan(mult)
    algorithm.setup(plan)
    return plan
