"""Run events as manipulators (libcosim's term): they change inputs and parameters on the grid.

Two kinds, one job each:

* :class:`InputManipulator` -- the value of one input as a function of (t, unmanipulated
  value); the step plan applies it whenever that input is set;
* a :class:`Manipulator` (``before_step(t)``, asked at every communication point before the
  inputs are exchanged): :class:`ScheduledEvents` applies parameter events and announces every
  event on the event channel when its time comes.

Event kinds:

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
from typing import Callable, Protocol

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
    """True once an event's time has come."""
    return t >= e.time - eps


class Manipulator(Protocol):
    """Changes inputs or parameters; asked at every communication point t before the exchange."""

    def before_step(self, t: float) -> None: ...


class ScheduledEvents:
    """Applies parameter events and announces every event (``emit(t, "INFO", text)``) when due."""

    def __init__(self, events: list[Event], set_parameter: Callable[[str, str, object], None],
                 emit: Callable[[float, str, str], None], eps: float):
        self._announce = sorted(events, key=lambda e: e.time)
        self._params = [e for e in self._announce if e.kind == "parameter"]
        self._set, self._emit, self._eps = set_parameter, emit, eps
        self._next = self._announce[0].time - eps if self._announce else math.inf

    def before_step(self, t: float) -> None:
        if t < self._next:
            return
        while self._announce and active_at(self._announce[0], t, self._eps):
            self._emit(t, "INFO", self._announce.pop(0).describe())
        while self._params and active_at(self._params[0], t, self._eps):
            e = self._params.pop(0)
            self._set(e.instance, e.variable, e.args["value"])
        self._next = self._announce[0].time - self._eps if self._announce else math.inf
