"""Observers watch a run: recorders (MCAP, memory), statistics, progress, flag events.

Call order, for every run: ``start(run)`` once before the first communication point,
``sample(t, k)`` at every logged communication point (the logged outputs are in the channel
buffers), ``event(t, level, message)`` whenever something is reported, ``finish(result)``
always, also when the run fails or is interrupted. An observer reads values through the
:class:`Channel` buffers and reports through :meth:`RunInfo.emit`; it needs nothing else of the
simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass
class Channel:
    """What is logged of one instance: names and positions in its output buffers.

    ``buffer[index[j]]`` is the current value of the double ``names[j]``;
    ``extra_buffer[extra_index[j]]`` that of the Integer/Boolean/Float32 ``extra_names[j]``, whose
    FMI type (``Int64``, ``Boolean``, ...) is ``extra_types[j]``.
    """

    instance: str
    names: list[str]
    index: list[int]
    buffer: object
    units: list[str] = field(default_factory=list)
    descriptions: list[str] = field(default_factory=list)
    extra_names: list[str] = field(default_factory=list)
    extra_index: list[int] = field(default_factory=list)
    extra_buffer: list = field(default_factory=list)
    extra_units: list[str] = field(default_factory=list)
    extra_descriptions: list[str] = field(default_factory=list)
    extra_types: list[str] = field(default_factory=list)


@dataclass
class RunResult:
    status: str  # "ok", "terminated" (an FMU ended it), "diverged", "error", "interrupted"
    message: str
    steps: int
    sim_time: float  # simulated duration [s]
    wall_time: float  # [s]
    overruns: int = 0  # real-time pacing: communication points reached late (see master.Pacer)
    worst_lateness: float = 0.0  # [s] the latest of them

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


@dataclass(frozen=True)
class RunInfo:
    """What an observer may know of a run (given to :meth:`Observer.start`)."""

    # (typed loosely: observing sits below loading and configuration in the engine's layers)
    system: Any  # the loaded :class:`~..load.system.System`
    config: Any  # the :class:`~..config.runfile.RunConfig`
    channels: list[Channel]
    h: float  # macro step [s]
    t0: float  # start time [s]
    nsteps: int
    multiples: dict[str, int]  # instance -> step multiple
    emit: Callable[..., None]  # report (t, level, message[, origin]) to every observer
    #: lays the compiled loop's rows out as records, in C (``row_layout(template, values, times,
    #: nanoseconds, counters).records(rows, ts, lts, first)``: :class:`..step.row_layout.RowLayout`)
    row_layout: Callable[..., Any]

    @property
    def log_interval(self) -> float:
        """Time between two logged samples [s]."""
        return self.h * self.config.log_every


class Observer:
    """Records or reports a run. Every hook is optional (see the module docstring).

    ``sample_rows(ts, ks, rows, column)``, where an observer defines it, takes a block of logged
    points of the compiled loop at once instead of one ``sample`` per point: ``ts``, ``ks`` their
    times [s] and indices (numpy arrays, float64 and int64), ``rows`` (points x values) every
    instance's output buffer side by side,
    ``column(buffer)`` the column where a channel's buffer starts (:attr:`RunInfo.row_layout`
    turns such rows into records of bytes in C). It must leave what ``sample``
    per point would (the same messages in the same order, the same statistics). A recorder
    (``records`` True) sees a block after every other observer, so that what they report about
    the block's points reaches it before it writes them.
    """

    sample_rows: Callable[..., None] | None = None
    records: bool = False

    def start(self, run: RunInfo) -> None: ...
    def sample(self, t: float, k: int) -> None: ...
    def event(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        """An event at ``t``; ``origin`` is set for an FMU's own log line: {"name": instance,
        "category": its log category, "status": the FMI status (OK, Warning, Discard, Error,
        Fatal)}."""

    def finish(self, result: RunResult) -> None: ...
