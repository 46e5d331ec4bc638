"""The one schema of a run file (TOML), as pydantic models; :func:`validate` turns its errors into
one line each.

Strict types everywhere (no string-to-number coercion, ``true`` is not a number, an integer is
accepted where a real is), finite numbers unless a bound may be ``inf``, positive steps, times,
durations and tolerances, unknown keys refused in every table with the closest known names, and
the times in order (start < stop, one step fits, events between start and stop, a sine's ``until``
after its start, at most :data:`MAX_STEPS` macro steps). What needs the loaded system (instance
and variable names, value types, the size of the recording) is checked by the master.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationError, model_validator

from ..errors import UserError
from .event_kinds import EVENT_KINDS, EventDoc
from .schema_types import Finite, Positive, PositiveInt, Scalar, Table, Target, _identifier

#: more macro steps than this is refused at once (1e9 steps of 10 us is 2.8 h simulated)
MAX_STEPS = 10**9


class SettleDoc(Table):
    outputs: list[Target] | None = None
    tolerance: Positive = 1e-8
    window: Positive = 0.05  # [s]
    time_limit: Positive = 5.0  # [s]

    @model_validator(mode="after")
    def _window_fits(self):
        if self.time_limit < self.window:
            raise ValueError(f"time_limit = {self.time_limit:g} s must be at least one window ({self.window:g} s)")
        return self


class LogDoc(Table):
    every: PositiveInt = 1
    variables: dict[str, list[str]] | None = None
    encoding: Literal["cdr", "json"] = "cdr"


class OutputDoc(Table):
    file: Annotated[str, Field(min_length=1)] | None = None
    max_gigabytes: Positive = 10.0  # refuse a run whose recording is estimated larger [GB]


class InputDoc(Table):
    file: Annotated[str, Field(min_length=1)]  # CSV table, relative to the run file
    instance: Annotated[str, Field(min_length=1)] | None = None  # the columns name this instance's inputs


class RunDoc(Table):
    system: Annotated[str, Field(min_length=1)]
    description: str = ""
    start_time: Finite = 0.0
    stop_time: Finite
    step: Positive
    start: Annotated[str, AfterValidator(_identifier)] = "rest"
    coupling: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    algebraic_loops: Literal["error", "iterate"] = "error"
    loop_tolerance: Positive = 1e-12
    loop_max_iterations: PositiveInt = 100
    settle: SettleDoc = SettleDoc()
    steps: dict[str, PositiveInt] = {}
    swap: dict[str, Annotated[str, Field(min_length=1)]] = {}
    native: bool = False
    realtime: Positive | None = None
    fmu_log: bool = False
    parameters: dict[str, dict[str, Scalar]] = {}
    events: list[EventDoc] = []
    inputs: list[InputDoc] = []
    log: LogDoc = LogDoc()
    output: OutputDoc = OutputDoc()
    limits: dict[Target, Annotated[float, Field(gt=0)]] = {}  # inf switches a default off

    @model_validator(mode="after")
    def _times_in_order(self):
        span = self.stop_time - self.start_time
        if span <= 0:
            raise ValueError(f"stop_time = {self.stop_time:g} s must be after start_time = {self.start_time:g} s")
        n = span / self.step
        if n > MAX_STEPS:
            raise ValueError(f"{span:g} s at step = {self.step:g} s is {n:.3g} steps, more than {MAX_STEPS:.0e}")
        if n < 1 - 1e-9:
            raise ValueError(f"step = {self.step:g} s is longer than the run ({span:g} s)")
        if abs(round(n) - n) > 1e-9 * max(n, 1):
            raise ValueError(f"stop_time - start_time = {span:g} s is not a whole number of steps of {self.step:g} s")
        for i, e in enumerate(self.events):
            if not self.start_time <= e.time <= self.stop_time:
                raise ValueError(
                    f"events[{i}]: time = {e.time:g} s is outside the run "
                    f"({self.start_time:g} s to {self.stop_time:g} s)"
                )
        return self


def _where(loc: tuple) -> str:
    """A pydantic error location as the run file spells it: ``events[0].time``, ``limits."rotor.y_*"``."""
    parts = []
    for i, p in enumerate(loc):
        if isinstance(p, int):
            parts.append(f"[{p}]")
        elif p == "[key]" or (p in EVENT_KINDS and i and isinstance(loc[i - 1], int)):
            continue  # pydantic's marks (a dict key, a union's tag), not keys of the file
        else:
            key = p if re.fullmatch(r"[A-Za-z0-9_-]+", p) else '"' + p.replace('"', '\\"') + '"'
            parts.append(("." if parts else "") + key)
    return "".join(parts)


def _message(err: Any) -> str:
    kind, msg = err["type"], err["msg"]
    if kind == "missing":
        return "missing"
    if kind == "value_error":
        return msg.removeprefix("Value error, ")
    if kind in ("model_attributes_type", "dict_type", "model_type"):
        msg = "must be a table"
    elif kind == "union_tag_not_found":
        msg = f"needs a kind ({', '.join(EVENT_KINDS)})"
    elif kind == "union_tag_invalid":
        return f"unknown event kind {err['ctx']['tag']!r} (known: {', '.join(EVENT_KINDS)})"
    else:
        msg = msg.replace("Input should be a valid", "must be a").replace("Input should be", "must be")
    got = repr(err.get("input"))
    return f"{msg}, got {got if len(got) <= 60 else got[:57] + '...'}"


def validate(d: dict, where: str) -> RunDoc:
    """The checked document of a parsed run file; every problem is one :class:`UserError` line."""
    try:
        return RunDoc.model_validate(d)
    except ValidationError as e:
        errs = e.errors(include_url=False)
        lines = [f"{_where(err['loc'])}: {_message(err)}" if err["loc"] else _message(err) for err in errs[:3]]
        more = f" (and {len(errs) - 3} more)" if len(errs) > 3 else ""
        raise UserError(f"{where}: " + "; ".join(lines) + more) from None
