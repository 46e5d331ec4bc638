"""Limits: bounds on outputs that stop a run as ``diverged`` when crossed.

A run file's ``[limits]`` table maps ``instance.variable`` glob patterns to bounds on the absolute
value, in the variable's own unit; an application may add defaults (the AMB layer: a multiple of
the retainer clearance on our rotor's displacements; a default may be a (bound, meaning) pair,
the meaning then quoted in the message), which the run file's entries override (a bound of
``inf`` switches a default off). Checked at every communication point, on the double outputs
the limits name (read for them where the run neither logs nor connects them)::

    [limits]
    "rotor.y_*" = 1e-3        # [m]
"""

from __future__ import annotations

import fnmatch
import math

from ..errors import Diverged, UserError
from .plan import StepPlan


def bound_of(entry: float | tuple[float, str]) -> tuple[float, str]:
    """(bound, meaning) of a limit entry: a bound, or an application's (bound, meaning) pair."""
    return entry if isinstance(entry, tuple) else (entry, "")


class Limits:
    """Bounds on outputs of a :class:`StepPlan`; :meth:`check` raises :class:`Diverged`."""

    def __init__(self, plan: StepPlan, bounds: dict[str, float], required: set[str]):
        """``required``: patterns that must match something (the run file's own; defaults may not)."""
        self.checks = []  # (buffer, index, bound, name)
        self.meaning: dict[str, str] = {}
        # a pattern must name a double output of the system: those of finite limits are read
        # (Simulation._read_for_limits), one switched off (inf) may name an output nobody reads
        matched = {
            pat
            for p in plan.instances
            for n in p.fmu.names("output")
            if p.fmu.var(n).is_double
            for pat in bounds
            if fnmatch.fnmatchcase(f"{p.name}.{n}", pat)
        }
        for p in plan.instances:
            for j, n in enumerate(p.outputs.names):
                full = f"{p.name}.{n}"
                hits = [pat for pat in bounds if fnmatch.fnmatchcase(full, pat)]
                if not hits:
                    continue
                bound, meaning = bound_of(bounds[max(hits, key=len)])  # the most specific pattern wins
                if math.isfinite(bound):
                    self.checks.append((p.outputs.values, j, bound, full))
                    self.meaning[full] = meaning
        for pat in sorted(required - matched):
            raise UserError(f"limits: {pat!r} matches no double output of the system (instance.variable)")

    def __bool__(self) -> bool:
        return bool(self.checks)

    def describe(self) -> str:
        return ", ".join(f"|{n}| <= {b:g}" for _, _, b, n in self.checks)

    def check(self, t: float) -> None:
        for buf, j, bound, name in self.checks:
            x = buf[j]
            if x > bound or x < -bound:
                raise Diverged(self.message(name, x, bound, t))

    def message(self, name: str, x: float, bound: float, t: float) -> str:
        """The one line of a crossed limit (with its meaning, where the application gave one)."""
        what = f" ({self.meaning[name]})" if self.meaning.get(name) else ""
        return f"limit reached: {name} = {x:.6g} beyond +/-{bound:g}{what} at t = {t:.9g} s"
