"""A candidate design's figures over the set: what the search minimizes.

A candidate is a point ``x`` of the unit cube, one coordinate per tunable (0 its lower bound, 1
its upper; a ``log`` tunable walks its range geometrically). Its figures, each the worst case
over the set's points (:class:`LoopSet`):

* stability: the largest real part of the closed-loop poles [1/s] at loop-gain factor 1 and, with
  a ``gain_range`` constraint, at both ends of the range (stability at the ends and at 1 is what
  the search asks; the reported gain range of a design is :func:`gain_range`'s scan);
* ``sensitivity_peak``: sigma_max(S) on the grid :data:`FREQUENCIES_HZ` (exact from
  :data:`EXACT_ABOVE` up, below it an upper bound: zone A's limit is 3);
* ``least_damping``: the smallest damping ratio of the closed-loop poles at gain 1;
* ``controller_gain``: sigma_max(C(jw)) [A/m] above a frequency.

The search's value orders candidates as Lampinen (2002) does for constrained differential
evolution: every feasible candidate before every infeasible one, the feasible by their goal (the
weighted sum of the goal's metrics; ``least_damping`` counts negatively: more is better), the
infeasible by their violation (the sum over points of how far each constraint is missed,
normalized: 100 1/s of a pole's real part, 1 of a sensitivity peak, 0.01 of a damping ratio,
10 % of a gain limit), an unstable candidate after every stable one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...components.analysis.loop_set import LoopSet, controller_gain
from ...components.controllers.position import ControllerDesign
from ...components.controllers.tunable import with_values
from .spec import Constraints, Tunable

#: [Hz] the search's frequency grid: log-spaced to 300 Hz, then 2.8 Hz apart to 2 kHz, where the
#: bending modes' narrow sensitivity peaks are
FREQUENCIES_HZ = np.concatenate([np.geomspace(1.0, 300.0, 120, endpoint=False), np.linspace(300.0, 2000.0, 600)])
#: sigma(S) peaks are exact from this value up; below it an upper bound (see LoopSet.sensitivity_peaks)
EXACT_ABOVE = 2.5
#: the value of a stable infeasible candidate before its violation is added (above every goal)
INFEASIBLE = 1e9
#: the value of a candidate unstable at some point at some gain it must be stable at
UNSTABLE = 2e9
#: a pole counts as stable with its real part below minus this [1/s]
POLE_MARGIN = 1.0
#: significant digits of a tuned value
DIGITS = 5
#: [Hz] where the controller's high-frequency gain is read without a constraint giving it
HIGH_GAIN_HZ = 2000.0


@dataclass
class Problem:
    """The tunables of a design over a loop set, with a goal and constraints."""

    loops: LoopSet
    design: dict  # the starting design's table (controllers.toml)
    tunables: dict[str, Tunable]
    goal: dict[str, float]
    constraints: Constraints
    _high: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        above = self.constraints.controller_gain.above_hz if self.constraints.controller_gain else HIGH_GAIN_HZ
        self._high = 2 * np.pi * np.geomspace(above, 10 * above, 40)

    @property
    def names(self) -> list[str]:
        return list(self.tunables)

    def values(self, x: np.ndarray) -> dict[str, float]:
        """{tunable: value in the design's units} of a unit-cube point, to :data:`DIGITS`
        significant digits (the design written is the design evaluated)."""
        out = {}
        for (name, t), u in zip(self.tunables.items(), np.clip(np.asarray(x, float), 0.0, 1.0)):
            v = t.from_ * (t.to / t.from_) ** u if t.scale == "log" else t.from_ + (t.to - t.from_) * u
            out[name] = float(f"{v:.{DIGITS}g}")
        return out

    def unit(self, values: dict[str, float]) -> np.ndarray:
        """The unit-cube point of tunable values (clipped to the bounds)."""
        out = []
        for name, t in self.tunables.items():
            v = values[name]
            u = (
                np.log(v / t.from_) / np.log(t.to / t.from_)
                if t.scale == "log" and v > 0
                else (v - t.from_) / (t.to - t.from_)
            )
            out.append(float(np.clip(u, 0.0, 1.0)))
        return np.array(out)

    def table(self, x: np.ndarray) -> dict:
        """The design table (controllers.toml) of a candidate."""
        return with_values(self.design, self.values(x))

    def controller(self, x: np.ndarray, name: str = "candidate") -> ControllerDesign:
        return ControllerDesign.from_dict(name, self.table(x))

    def gains(self) -> list[float]:
        """The loop-gain factors every point must be stable at."""
        r = self.constraints.gain_range
        return sorted({1.0, *(r or ())})

    def evaluate(self, x: np.ndarray) -> dict:
        """The candidate's figures and its search ``value`` (see the module docstring)."""
        des = self.controller(x)
        c = self.constraints
        out: dict = {}
        unstable = 0.0
        for g in self.gains():
            poles = self.loops.poles(des, g)
            worst = np.array([p.real.max() for p in poles])
            unstable += float(np.maximum(worst + POLE_MARGIN, 0.0).sum()) / 100.0
            out[f"max_real_at_{g:g}"] = float(worst.max())
            if g == 1.0:
                zeta = np.array([_least_damping(p) for p in poles])
        out["least_damping"] = float(zeta.min())
        out["controller_gain"] = controller_gain(des, self._high)
        out["sensitivity_peak"] = np.nan
        if unstable > 0:
            out.update(violation=unstable, feasible=False, goal=np.nan, value=UNSTABLE + unstable)
            return out
        peaks = self.loops.sensitivity_peaks(des, floor=EXACT_ABOVE)
        out["sensitivity_peak"] = float(peaks[:, 0].max())
        out["worst_point"] = int(np.argmax(peaks[:, 0]))
        out["sensitivity_peak_hz"] = float(self.loops.w[int(peaks[out["worst_point"], 1])] / (2 * np.pi))
        violation = 0.0
        if c.sensitivity_peak is not None:
            violation += float(np.maximum(peaks[:, 0] - c.sensitivity_peak, 0.0).sum())
        if c.least_damping is not None:
            violation += float(np.maximum(c.least_damping - zeta, 0.0).sum()) / 0.01
        if c.controller_gain is not None:
            violation += max(out["controller_gain"] / c.controller_gain.max - 1.0, 0.0) / 0.1
        goal = 0.0
        for metric, weight in self.goal.items():
            goal += weight * (-out[metric] if metric == "least_damping" else out[metric])
        out.update(violation=violation, feasible=violation == 0.0, goal=goal)
        out["value"] = goal if violation == 0.0 else INFEASIBLE + violation
        return out


def _least_damping(poles: np.ndarray) -> float:
    osc = poles[poles.imag > 0]
    return float(np.min(-osc.real / np.abs(osc))) if osc.size else 1.0
