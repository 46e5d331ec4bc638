"""``start = "settle"``: a start that works for any FMUs.

After initialization the loop is stepped with every run event held off (manipulated inputs keep
their unmanipulated values, nothing is logged) until every watched output stays within
``tolerance`` (its own unit, max - min) over one whole ``window``; then the run's clock starts
at ``start_time``. The FMUs' own time goes on from where settling ended, so an FMU sees
t_fmu = t + settle time. Run-file table::

    [settle]
    outputs = ["rotor.y_*"]   # instance.variable glob patterns (default: every logged double)
    tolerance = 1e-8          # [unit of each output]
    window = 0.05             # [s]
    time_limit = 5.0          # [s] of simulated time; not settled by then is an error
"""

from __future__ import annotations

import fnmatch
import math
from typing import Any

from ..errors import Diverged, UserError
from .plan import StepPlan


def watched_outputs(plan: StepPlan, patterns: list[str] | None) -> list[tuple[Any, list[int], list[str]]]:
    """(output buffer, indices, names) per instance of the outputs matching ``instance.glob``."""
    out = []
    for p in plan.instances:
        names = p.outputs.names
        if patterns is None:
            idx = list(range(len(names)))
        else:
            idx = [j for j, n in enumerate(names) if any(fnmatch.fnmatchcase(f"{p.name}.{n}", pat) for pat in patterns)]
        if idx:
            out.append((p.outputs.values, idx, [f"{p.name}.{names[j]}" for j in idx]))
    if patterns is not None:
        found = {n for _, _, names in out for n in names}
        for pat in patterns:
            if not any(fnmatch.fnmatchcase(n, pat) for n in found):
                raise UserError(
                    f"settle.outputs: {pat!r} matches no double output read by the run "
                    f"(give them as instance.variable; logged or connected outputs only)"
                )
    if not out:
        raise UserError("start = 'settle': no outputs to watch")
    return out


class _Spans:
    """The smallest and largest value of every watched output over the current window."""

    def __init__(self, watch: list[tuple[Any, list[int], list[str]]]):
        self.watch = watch
        self.reset()

    def reset(self) -> None:
        self.lo = [[math.inf] * len(idx) for _, idx, _ in self.watch]
        self.hi = [[-math.inf] * len(idx) for _, idx, _ in self.watch]

    def widen(self) -> None:
        """Take the outputs' current values in."""
        for (buf, idx, _), lo, hi in zip(self.watch, self.lo, self.hi):
            for m, j in enumerate(idx):
                x = buf[j]
                if x < lo[m]:
                    lo[m] = x
                if x > hi[m]:
                    hi[m] = x

    def worst(self) -> tuple[str, float]:
        """(name, span) of the output that moved most in the window."""
        spans = [
            (n, u[m] - lo[m]) for (_, _, names), lo, u in zip(self.watch, self.lo, self.hi) for m, n in enumerate(names)
        ]
        return max(spans, key=lambda s: s[1])


def settle(plan: StepPlan, algorithm, cfg, t0: float, h: float) -> float:
    """Step until settled; returns the FMU time spent [s]. ``cfg`` is a :class:`~.runfile.SettleConfig`."""
    spans = _Spans(watched_outputs(plan, cfg.outputs))
    window = max(1, round(cfg.window / h))
    limit = max(window, round(cfg.time_limit / h))
    worst = ("", math.inf)
    k = 0
    try:
        for k in range(limit + 1):
            due = [p for p in plan.instances if k % p.multiple == 0]
            algorithm.communicate(-math.inf, due)  # no event is active before the run starts
            spans.widen()
            if k and k % window == 0:
                worst = spans.worst()
                if worst[1] <= cfg.tolerance:
                    return k * h
                spans.reset()
            if k < limit:
                for p in due:
                    p.do_step(t0 + k * h, p.multiple * h)
    except Diverged as e:
        raise UserError(
            f"start = 'settle': the loop diverged while settling, {k * h:.6g} s after the start ({e})"
        ) from None
    raise UserError(
        f"start = 'settle': not settled within time_limit = {cfg.time_limit:g} s: {worst[0]} still moved "
        f"{worst[1]:.3g} over the last {cfg.window:g} s window (tolerance {cfg.tolerance:g}); "
        f"raise time_limit or tolerance"
    )
