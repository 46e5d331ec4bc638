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

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, Field, ValidationError, model_validator

from ..errors import UserError
from ..work_limits import FMU_VARIABLES
from .event_kinds import EVENT_KINDS, EventDoc
from .schema_types import Finite, Positive, PositiveInt, Scalar, Table, Target, _identifier, location

#: more macro steps than this is refused at once (1e9 steps of 10 us is 2.8 h simulated)
MAX_STEPS = 10**9


class SettleDoc(Table):
    """``[settle]``: how ``start = "settle"`` finds the rest point (run the loop until it is still)."""

    outputs: list[Target] | None = None
    """The outputs that must come to rest, as ``instance.variable`` glob patterns (default: every output)."""
    tolerance: Positive = 1e-8
    """[unit of each output] The largest change over a window that counts as at rest."""
    window: Positive = 0.05
    """[s] The span over which the outputs must stay within ``tolerance``."""
    time_limit: Positive = 5.0
    """[s] Simulated time after which an unsettled loop is an error."""

    @model_validator(mode="after")
    def _window_fits(self):
        if self.time_limit < self.window:
            raise ValueError(f"time_limit = {self.time_limit:g} s must be at least one window ({self.window:g} s)")
        return self


class LogDoc(Table):
    """``[log]``: what the recording holds."""

    every: PositiveInt = 1
    """Log every N-th macro step."""
    variables: dict[str, list[str]] | None = None
    """Glob patterns of the variables to log, per instance (``{ rotor = ["y_*"] }``; default: every output)."""
    encoding: Literal["cdr", "json"] = "cdr"
    """MCAP message encoding: binary ROS 2 messages (``cdr``) or JSON."""


class OutputDoc(Table):
    """``[output]``: where the recording goes."""

    file: Annotated[str, Field(min_length=1)] | None = None
    """The MCAP file, relative to the current folder (``amb-cosim run -o`` overrides it)."""
    max_gigabytes: Positive = 10.0
    """[GB] A run whose recording is estimated larger is refused before it starts."""


class InputDoc(Table):
    """``[[inputs]]``: inputs driven from a CSV table (``time`` then one column per input)."""

    file: Annotated[str, Field(min_length=1)]
    """The CSV table, relative to the run file."""
    instance: Annotated[str, Field(min_length=1)] | None = None
    """The instance whose inputs the columns name (default: columns are ``instance.variable``)."""


class RunDoc(Table):
    """A run file: the system, the times, the start, events and inputs, what is logged and where."""

    system: Annotated[str, Field(min_length=1)]
    """The system: an SSP 1.0 ``.ssd`` file or ``.ssp`` archive, relative to the run file."""
    description: str = ""
    """One line saying what the run is (recorded in the MCAP's metadata)."""
    start_time: Finite = 0.0
    """[s] Simulation start time (>= 0: a recording's times are unsigned nanoseconds)."""
    stop_time: Finite
    """[s] Simulation stop time: a whole number of steps after ``start_time``."""
    step: Positive
    """[s] The macro step (communication step size)."""
    start: Annotated[str, AfterValidator(_identifier)] = "rest"
    """How the FMUs start: ``rest`` (their start values), ``settle`` (run until still, see ``[settle]``)
    or an application's initializer (``levitated``: our FMUs at their static equilibrium)."""
    coupling: Literal["gauss-seidel", "jacobi"] = "gauss-seidel"
    """Order of a communication point: outputs in feedthrough order (``gauss-seidel``), or every output
    read before any input is set (``jacobi``, as libcosim and ecos do)."""
    algebraic_loops: Literal["error", "iterate"] = "error"
    """An algebraic loop is refused naming its links (``error``) or solved by fixed-point iteration."""
    loop_tolerance: Positive = 1e-12
    """Relative change of the loop's outputs that ends the iteration."""
    loop_max_iterations: PositiveInt = 100
    """Iterations after which a loop that has not converged stops the run."""
    settle: SettleDoc = SettleDoc()
    """How ``start = "settle"`` decides the loop is at rest."""
    steps: dict[str, PositiveInt] = {}
    """Per instance, its step as an integer multiple of the macro step (default 1)."""
    swap: dict[str, Annotated[str, Field(min_length=1)]] = {}
    """Per instance, another FMU in its place (path relative to the run file)."""
    native: bool = False
    """Our native (C) FMUs where they exist (as ``amb-cosim run --native``)."""
    realtime: Positive | None = None
    """Pace the run to wall-clock time x this factor (1 = real time; default: as fast as it goes)."""
    fmu_log: bool = False
    """The FMUs' debug logging on: every log line on ``/events`` and stderr (as ``run --fmu-log``)."""
    max_fmu_variables: PositiveInt = FMU_VARIABLES
    """Refuse an FMU whose modelDescription declares more variables than this (before it is parsed)."""
    parameters: dict[str, dict[str, Scalar]] = {}
    """Per instance, parameter and start values (over the ``.ssd``'s bindings), in the FMU's units."""
    events: list[EventDoc] = []
    """``[[events]]``: impulses, steps, ramps, sines, square waves and parameter changes (one table each)."""
    inputs: list[InputDoc] = []
    """``[[inputs]]``: inputs driven from CSV tables."""
    log: LogDoc = LogDoc()
    """What is logged."""
    output: OutputDoc = OutputDoc()
    """Where the recording goes."""
    limits: dict[Target, Annotated[float, Field(gt=0)]] = {}
    """[unit of each output] Bounds on ``|value|`` per ``instance.variable`` glob pattern that stop a
    diverging run; ``inf`` switches a machine's default limit off."""

    @model_validator(mode="after")
    def _times_in_order(self):
        if self.start_time < 0:
            raise ValueError(
                f"start_time = {self.start_time:g} s must be >= 0 (a recording's times are unsigned nanoseconds)"
            )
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
    kept = [
        p for i, p in enumerate(loc) if not (p == "[key]" or (p in EVENT_KINDS and i and isinstance(loc[i - 1], int)))
    ]  # (pydantic's marks: a dict key, a union's tag; not keys of the file)
    return location(tuple(kept))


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
