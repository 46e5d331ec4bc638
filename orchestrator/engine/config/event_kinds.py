"""Every kind of run event, defined once: its run-file table and its waveform.

An event acts on one input (or, ``parameter``, on a tunable parameter) from ``time`` on; it is
applied at communication points, from the first macro step t_k >= time - h/1000 (``eps``) on.

A waveform is given as a *term* over an interval of points [t0, t1] (both at or after the
event's start), applied in event order to the input's unmanipulated value v:

* ``("set", c)``                 v = c
* ``("add", c)``                 v += c
* ``("sine", c, w, te, ph)``     v += c sin(w (t - te) + ph)   (w [rad/s], ph [rad])
* ``("ramp", v0, v1, te, d)``    v = v0 + (v1 - v0) f,  f = (t - te) / d clipped to [0, 1]

or :data:`SKIP` (nothing in the interval) or :data:`CHANGES` (the term is not one over the
interval: the event ends or switches inside it). At a single point (t0 == t1) a term is always
given. The Python loop applies the terms at each point (:func:`apply_term`); the compiled loop
runs the same terms over a block of points in C (``step/fastpath.c``), so both give the same
values bit for bit. A new kind whose waveform is made of these terms is one :class:`EventKind`
here (its table and :meth:`~EventKind.term`), nothing else.

Kinds (units: those of the target; times [s], frequencies [Hz]):

* ``impulse``  adds ``amplitude`` for time <= t < time + duration
* ``step``     sets the input to ``value`` from ``time`` on (over any connection)
* ``ramp``     from ``time`` goes linearly from ``from`` (default: the input's value then)
               to ``value`` over ``duration``, then holds ``value``
* ``sine``     adds ``amplitude * sin(2 pi frequency (t - time) + phase)`` from ``time``
               (until ``until`` if given)
* ``square``   adds ``+amplitude`` for the first half of every period 1/frequency from
               ``time`` and ``-amplitude`` for the second (until ``until`` if given)
* ``parameter`` sets a tunable parameter to ``value`` at ``time`` (applied once)
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Discriminator, Field, model_validator

from .schema_types import Finite, Positive, Timed

#: a term (see the module docstring); ``SKIP`` and ``CHANGES`` are the two non-terms
Term = tuple
SKIP: Term = ("skip",)
CHANGES = None


def apply_term(term: Term, v: float, t: float) -> float:
    """The value after ``term`` at time ``t`` [s], from ``v`` (the C loop's ``apply``)."""
    kind = term[0]
    if kind == "set":
        return term[1]
    if kind == "add":
        return v + term[1]
    if kind == "ramp":
        _, v0, v1, te, d = term
        return v0 + (v1 - v0) * min(max((t - te) / d, 0.0), 1.0)
    return v + term[1] * math.sin(term[2] * (t - term[3]) + term[4])


class Impulse(Timed):
    """Adds ``amplitude`` for ``time <= t < time + duration``."""

    kind: Literal["impulse"]
    amplitude: Finite
    """[unit of the target] The value added."""
    duration: Positive
    """[s] How long it is added."""


class Step(Timed):
    """Sets the input to ``value`` from ``time`` on (over any connection)."""

    kind: Literal["step"]
    value: Finite
    """[unit of the target] The value from then on."""


class Ramp(Timed):
    """Goes linearly from ``from`` to ``value`` over ``duration``, then holds ``value``."""

    kind: Literal["ramp"]
    value: Finite
    """[unit of the target] The value at the end of the ramp and after it."""
    duration: Positive
    """[s] The ramp's length."""
    from_: Finite | None = Field(None, alias="from")
    """[unit of the target] The value at its start (default: the input's value then)."""


class _Until(Timed):
    until: Finite | None = None
    """[s] When it ends (default: it runs to the end of the run)."""

    @model_validator(mode="after")
    def _until_after_time(self):
        if self.until is not None and self.until <= self.time:
            raise ValueError(f"until = {self.until:g} s must be after time = {self.time:g} s")
        return self


class Sine(_Until):
    """Adds ``amplitude * sin(2 pi frequency (t - time) + phase)`` from ``time``."""

    kind: Literal["sine"]
    amplitude: Finite
    """[unit of the target] The sine's amplitude."""
    frequency: Finite
    """[Hz] The sine's frequency."""
    phase_deg: Finite | None = None
    """[deg] Its phase at ``time`` (default 0)."""


class Square(_Until):
    """Adds ``+amplitude`` for the first half of every period ``1/frequency`` and ``-amplitude`` for the second."""

    kind: Literal["square"]
    amplitude: Finite
    """[unit of the target] The wave's amplitude."""
    frequency: Positive
    """[Hz] The wave's frequency."""


class ParameterEvent(Timed):
    """Sets a tunable parameter to ``value`` at ``time`` (applied once)."""

    kind: Literal["parameter"]
    value: Finite
    """[unit of the parameter] Its new value."""


class EventKind:
    """One kind of event: its run-file table and its waveform.

    :meth:`term` gives the event's term over [t0, t1] (``time``: the event's time, ``a``: its
    arguments, ``held``: the input's value when the event started, or None where not known);
    :meth:`at` its term at one point (the same as over [t, t]); :meth:`edges` the times at or
    after which the term may change (the event's start excluded).
    """

    table: type[Timed]
    #: True where the waveform starts from the input's value at the event's start (a ramp's ``from``)
    holds_start = False

    def term(self, a: dict, time: float, t0: float, t1: float, eps: float, held: float | None) -> Term | None:
        raise NotImplementedError

    def at(self, a: dict, time: float, t: float, eps: float, held: float | None) -> Term:
        term = self.term(a, time, t, t, eps, held)
        assert term is not CHANGES  # (a term over a single point is always one program)
        return term

    def edges(self, a: dict, time: float, eps: float, t: float) -> list[float]:
        return []


def _until_over(a: dict, t0: float, t1: float, eps: float) -> Term | None:
    """SKIP after ``until``, CHANGES where it falls inside [t0, t1], else () (still running)."""
    if "until" in a and t0 >= a["until"] - eps:
        return SKIP
    if "until" in a and t1 >= a["until"] - eps:
        return CHANGES
    return ()


class ImpulseKind(EventKind):
    table = Impulse

    def term(self, a, time, t0, t1, eps, held):
        if t0 - time >= a["duration"] - eps:
            return SKIP
        if t1 - time >= a["duration"] - eps:
            return CHANGES
        return ("add", a["amplitude"])

    def edges(self, a, time, eps, t):
        return [time + a["duration"] - eps]


class StepKind(EventKind):
    table = Step

    def term(self, a, time, t0, t1, eps, held):
        return ("set", a["value"])


class RampKind(EventKind):
    table = Ramp
    holds_start = True

    def term(self, a, time, t0, t1, eps, held):
        v0 = a.get("from", held)
        if v0 is None:
            return CHANGES  # its start value is not known yet (the point it starts at knows it)
        if (t0 - time) / a["duration"] < 1.0:
            return ("ramp", v0, a["value"], time, a["duration"])  # running (held at its end)
        return ("set", v0 + (a["value"] - v0) * 1.0)

    def edges(self, a, time, eps, t):
        return [time + a["duration"]]


class SineKind(EventKind):
    table = Sine

    def term(self, a, time, t0, t1, eps, held):
        over = _until_over(a, t0, t1, eps)
        if over != ():
            return over
        return ("sine", a["amplitude"], 2 * math.pi * a["frequency"], time, math.radians(a.get("phase_deg", 0.0)))

    def edges(self, a, time, eps, t):
        return [a["until"] - eps] if "until" in a else []


class SquareKind(EventKind):
    table = Square

    @staticmethod
    def _half(a: dict, time: float, eps: float, t: float) -> int:
        """The index of the half period that point t belongs to (a switch acts from t >= edge - eps)."""
        return math.floor((t - time + eps) * 2.0 * a["frequency"])

    def term(self, a, time, t0, t1, eps, held):
        over = _until_over(a, t0, t1, eps)
        if over != ():
            return over
        k = self._half(a, time, eps, t0)
        if self._half(a, time, eps, t1) != k:
            return CHANGES
        return ("add", a["amplitude"] if k % 2 == 0 else -a["amplitude"])

    def edges(self, a, time, eps, t):
        nxt = time + (self._half(a, time, eps, t) + 1) / (2.0 * a["frequency"]) - eps
        return [nxt, *([a["until"] - eps] if "until" in a else [])]


class ParameterKind(EventKind):
    """Applied once at its time by the master (not a waveform of an input)."""

    table = ParameterEvent


#: kind name -> its definition
KINDS: dict[str, EventKind] = {
    "impulse": ImpulseKind(),
    "step": StepKind(),
    "ramp": RampKind(),
    "sine": SineKind(),
    "square": SquareKind(),
    "parameter": ParameterKind(),
}
EVENT_KINDS = tuple(KINDS)
#: a run file's ``[[events]]`` table: one of the kinds' tables, told apart by ``kind``
EventDoc = Annotated[Impulse | Step | Ramp | Sine | Square | ParameterEvent, Discriminator("kind")]
