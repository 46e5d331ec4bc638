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


    def next_change(self, t: float) -> float:
        """The first time after ``t`` where this input's manipulation may change form (an event
        starting or ending); inf when none. An estimate: :meth:`terms_over` decides."""
        times = []
        for e in self.events:
            a = e.args
            times.append(e.time - self.eps)
            if e.kind == "impulse":
                times.append(e.time + a["duration"] - self.eps)
            elif e.kind == "ramp":
                times.append(e.time + a["duration"])
            elif e.kind == "sine" and "until" in a:
                times.append(a["until"] - self.eps)
        return min((x for x in times if x > t), default=math.inf)

    def terms_over(self, t0: float, t1: float) -> list[tuple] | None:
        """The manipulation as one program for every t0 <= t <= t1, or None where it changes form
        there (an event starts or ends, a ramp runs). The program, applied in order to the base
        value v, gives ``self(t, base)`` exactly (the same operations in the same order):
        ("set", c): v = c; ("add", c): v += c; ("sine", amplitude, 2 pi f, time, phase [rad]):
        v += amplitude * sin(2 pi f * (t - time) + phase)."""
        terms = []
        for i, e in enumerate(self.events):
            x = e.args
            if t1 < e.time - self.eps:
                continue                                # not started anywhere in [t0, t1]
            if t0 < e.time - self.eps:
                return None                             # starts inside
            dt0, dt1 = t0 - e.time, t1 - e.time
            if e.kind == "impulse":
                if dt0 >= x["duration"] - self.eps:
                    continue                            # over
                if dt1 >= x["duration"] - self.eps:
                    return None                         # ends inside
                terms.append(("add", x["amplitude"]))
            elif e.kind == "step":
                terms = [("set", x["value"])]
            elif e.kind == "ramp":
                v0 = x.get("from", self._ramp_from.get(i))
                if v0 is None or dt0 / x["duration"] < 1.0:
                    return None                         # running (or never evaluated)
                terms = [("set", v0 + (x["value"] - v0) * 1.0)]
            elif e.kind == "sine":
                if "until" in x and t0 >= x["until"] - self.eps:
                    continue                            # over
                if "until" in x and t1 >= x["until"] - self.eps:
                    return None                         # ends inside
                terms.append(("sine", x["amplitude"], 2 * math.pi * x["frequency"], e.time,
                              math.radians(x.get("phase_deg", 0.0))))
        return terms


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

    @property
    def next_time(self) -> float:
        """The time from which the next call of :meth:`before_step` has work (inf: none)."""
        return self._next

    def before_step(self, t: float) -> None:
        if t < self._next:
            return
        while self._announce and active_at(self._announce[0], t, self._eps):
            self._emit(t, "INFO", self._announce.pop(0).describe())
        while self._params and active_at(self._params[0], t, self._eps):
            e = self._params.pop(0)
            self._set(e.instance, e.variable, e.args["value"])
        self._next = self._announce[0].time - self._eps if self._announce else math.inf
