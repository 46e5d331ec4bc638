"""Run events as manipulators (libcosim's term): they change inputs and parameters on the grid.

Two kinds, one job each:

* :class:`InputManipulator` -- the value of one input as a function of (t, unmanipulated
  value); the step plan applies it whenever that input is set;
* a :class:`Manipulator` (``before_step(t)``, asked at every communication point before the
  inputs are exchanged): :class:`ScheduledEvents` applies parameter events and announces every
  event on the event channel when its time comes.

What each event kind does is defined once, in :mod:`..config.event_kinds`, as terms over an
interval of points; the Python loop applies them point by point, the compiled loop a block at a
time. Times are applied at communication points: an event at ``time`` acts from the first macro
step t_k >= time - h/1000 on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from ..config.event_kinds import CHANGES, KINDS, SKIP, Term, apply_term
from ..config.runfile import Event


@dataclass
class InputManipulator:
    """Value of one input as a function of (t, base) where base is its unmanipulated value."""

    events: list[Event]
    eps: float

    def __post_init__(self) -> None:
        self._kinds = [KINDS[e.kind] for e in self.events]
        #: the input's value when an event that holds it started (a ramp's default ``from``)
        self._held: dict[int, float] = {}

    def __call__(self, t: float, base: float) -> float:
        v = base
        for i, e in enumerate(self.events):
            if t >= e.time - self.eps:
                kind = self._kinds[i]
                if kind.holds_start:
                    self._held.setdefault(i, v)
                term = kind.at(e.args, e.time, t, self.eps, self._held.get(i))
                if term is not SKIP:
                    v = apply_term(term, v, t)
        return v

    def next_change(self, t: float) -> float:
        """The first time after ``t`` where this input's manipulation may change form (an event
        starting or ending); inf when none. An estimate: :meth:`terms_over` decides."""
        times = []
        for e, kind in zip(self.events, self._kinds):
            times += [e.time - self.eps, *kind.edges(e.args, e.time, self.eps, t)]
        return min((x for x in times if x > t), default=math.inf)

    def terms_over(self, t0: float, t1: float) -> list[Term] | None:
        """The manipulation as one program of terms (:mod:`..config.event_kinds`) for every
        t0 <= t <= t1, or None where it changes form there (an event starts or ends).
        Applied in order to the base value, it gives ``self(t, base)`` exactly."""
        terms: list[Term] = []
        for i, e in enumerate(self.events):
            if t1 < e.time - self.eps:
                continue  # not started anywhere in [t0, t1]
            if t0 < e.time - self.eps:
                return None  # starts inside
            term = self._kinds[i].term(e.args, e.time, t0, t1, self.eps, self._held.get(i))
            if term is CHANGES:
                return None
            if term is not SKIP:
                terms = [term] if term[0] == "set" else [*terms, term]
        return terms


def active_at(e: Event, t: float, eps: float) -> bool:
    """True once an event's time has come."""
    return t >= e.time - eps


class Manipulator(Protocol):
    """Changes inputs or parameters; asked at every communication point t before the exchange."""

    def before_step(self, t: float) -> None: ...


class ScheduledEvents:
    """Applies parameter events and announces every event (``emit(t, "INFO", text)``) when due."""

    def __init__(
        self,
        events: list[Event],
        set_parameter: Callable[[str, str, object], None],
        emit: Callable[[float, str, str], None],
        eps: float,
    ):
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
