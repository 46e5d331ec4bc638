"""Run events as input manipulators (libcosim's term): functions of time applied on the grid.

* ``impulse``  adds ``amplitude`` to the input for time <= t < time + duration
* ``step``     sets the input to ``value`` from ``time`` on (over any connection)
* ``ramp``     from ``time`` goes linearly from ``from`` (default: the input's value then)
               to ``value`` over ``duration``, then holds ``value``
* ``sine``     adds ``amplitude * sin(2 pi frequency (t - time) + phase)`` from ``time``
               (until ``until`` if given)
* ``parameter`` sets a tunable parameter to ``value`` at ``time`` (applied once)

Times are applied at communication points: an event at ``time`` acts from the first macro
step t_k >= time - h/1000 on.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .runfile import Event


@dataclass
class InputManipulator:
    """Value of one input as a function of (t, base) where base is its unmanipulated value."""

    events: list[Event]
    eps: float

    def __post_init__(self):
        self._ramp_from: dict[int, float] = {}

    def __call__(self, t: float, base: float) -> float:
        v = base
        for i, e in enumerate(self.events):
            a = e.args
            if t < e.time - self.eps:
                continue
            dt = t - e.time
            if e.kind == "impulse":
                if dt < a["duration"] - self.eps:
                    v += a["amplitude"]
            elif e.kind == "step":
                v = a["value"]
            elif e.kind == "ramp":
                v0 = a.get("from", self._ramp_from.setdefault(i, v))
                frac = min(max(dt / a["duration"], 0.0), 1.0)
                v = v0 + (a["value"] - v0) * frac
            elif e.kind == "sine":
                if "until" not in a or t < a["until"] - self.eps:
                    v += a["amplitude"] * math.sin(2 * math.pi * a["frequency"] * dt + math.radians(a.get("phase_deg", 0.0)))
        return v


def active_at(e: Event, t: float, eps: float) -> bool:
    """True once an event's time has come (used to announce events on the log channel)."""
    return t >= e.time - eps
