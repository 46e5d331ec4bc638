"""Run statistics, progress and log printing: observers any system can use, and the summary text.

:class:`StatsObserver` keeps, over the logged points, the peak |value| of some outputs and the
time some 0/1 flag outputs are set; which outputs is the application's choice (:meth:`track`),
the engine tracks none. An observer with a ``figures()`` method adds what it returns to the run's
summary (:func:`.run.run_config`).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .observer import Observer, RunInfo, RunResult


@dataclass
class Stats:
    dt_log: float  # logging interval [s]
    peak: dict[str, float] = field(default_factory=dict)  # "inst.output" -> max |x| [its unit]
    flag_time: dict[str, float] = field(default_factory=dict)  # "inst.flag" -> time set [s]
    samples: int = 0

    def update(self, tracked: list[tuple[int, str, str]], values) -> None:
        for i, kind, key in tracked:
            v = values[i]
            if kind == "peak":
                if abs(v) > self.peak[key]:
                    self.peak[key] = abs(v)
            elif v >= 0.5:
                self.flag_time[key] += self.dt_log


class StatsObserver(Observer):
    """Keeps :class:`Stats` of the logged samples during a run: peaks of the outputs and set times
    of the flags :meth:`track` chooses. The set time of a flag is counted as (number of logged
    samples with the flag set) x (logging interval)."""

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        """Which of an instance's logged ``names`` get figures: [(index, "peak" | "flag", key)],
        the key's figure registered in :attr:`stats` (here none)."""
        return []

    def start(self, run: RunInfo) -> None:
        self.stats = Stats(dt_log=run.log_interval)
        self._tracked = []
        for ch in run.channels:
            tr = self.track(ch.instance, ch.names)
            if tr:
                self._tracked.append((ch.buffer, [(ch.index[i], kind, key) for i, kind, key in tr]))
        self._columns: tuple | None = None  # see sample_rows

    def sample(self, t: float, k: int) -> None:
        for buf, tr in self._tracked:
            self.stats.update(tr, buf)
        self.stats.samples += 1

    def sample_rows(self, ts, ks, rows, column) -> None:
        """A block of points at once: the same peaks, and the same sums of the logging interval."""
        st = self.stats
        if self._columns is None:  # the tracked outputs' columns in the rows: (peaks, flags)
            tracked = [(column(buf) + i, kind, key) for buf, tr in self._tracked for i, kind, key in tr]
            self._columns = tuple(
                (
                    np.array([c for c, k, _ in tracked if (k == "peak") == peak], int),
                    [key for _, k, key in tracked if (k == "peak") == peak],
                )
                for peak in (True, False)
            )
        (peak_cols, peak_keys), (flag_cols, flag_keys) = self._columns
        if peak_keys:
            highest = np.max(np.abs(rows[:, peak_cols]), axis=0)
            for key, v in zip(peak_keys, highest.tolist()):
                st.peak[key] = max(st.peak[key], v)
        if flag_keys:
            counts = np.count_nonzero(rows[:, flag_cols] >= 0.5, axis=0)
            for key, count in zip(flag_keys, counts.tolist()):
                for _ in range(count):
                    st.flag_time[key] += st.dt_log  # added one by one, as per point
        st.samples += len(ts)


def recorded_stats(
    signals: dict[str, dict[str, np.ndarray]], dt_log: float, track: Callable[[Stats, str, list[str]], list]
) -> Stats:
    """The :class:`Stats` a run kept, from its recorded ``signals`` ({topic: {field: array}},
    :func:`..readback.readback.read_signals`) logged every ``dt_log`` [s]; ``track`` as
    :meth:`StatsObserver.track`, given the stats to register its keys in."""
    st = Stats(dt_log=dt_log)
    for topic, sig in signals.items():
        names = [k for k in sig if k != "t"]
        tracked = track(st, topic.lstrip("/"), names)
        if tracked:
            arr = np.column_stack([sig[n] for n in names])
            for i, kind, key in tracked:
                col = arr[:, i]
                if kind == "peak":
                    st.peak[key] = float(np.max(np.abs(col)))
                else:
                    st.flag_time[key] = float(np.count_nonzero(col >= 0.5) * st.dt_log)
    return st


class Progress(Observer):
    """A tqdm progress bar of simulated time on a terminal (stderr), refreshed at most 10 times a second."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream

    def start(self, run: RunInfo) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=max(run.nsteps, 1), file=self.stream, unit="step", mininterval=0.1, leave=False, dynamic_ncols=True
        )
        self._k = 0

    def sample(self, t: float, k: int) -> None:
        self._bar.update(k - self._k)
        self._k = k

    def finish(self, result: RunResult) -> None:
        self._bar.close()


class FmuLogPrinter(Observer):
    """Prints every FMU log line as it is reported: ``[t] instance category status: message``."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream

    def event(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        if origin is not None:
            print(
                f"[{t:.9g} s] {origin['name']} {origin['category'] or '-'} {origin['status']}: {message}",
                file=self.stream,
            )


def format_summary(info: dict) -> str:
    """One screen of text from a summary dict (see :func:`.run.summary_dict`)."""
    lines = [
        f"status           {info['status']}" + (f"  ({info['message']})" if info.get("message") else ""),
        f"simulated        {info['sim_time']:.6g} s in {info['steps']} steps of {info['step']:.3g} s",
    ]
    if info.get("wall_time") is not None:
        lines.append(
            f"wall time        {info['wall_time']:.3f} s   real-time factor {info['real_time_factor']:.3g} "
            f"({'faster' if info['real_time_factor'] >= 1 else 'slower'} than real time)"
        )
    if info.get("loop"):
        lines.append(f"stepping loop    {info['loop']}")
    if info.get("realtime"):
        lines.append(
            f"real time        paced x{info['realtime']:g}: {info['overruns']} overrun(s)"
            + (f", worst {info['worst_lateness'] * 1e3:.3g} ms late" if info["overruns"] else "")
        )
    if info.get("fmu_log_lines") or info.get("fmu_log"):
        lines.append(
            f"FMU log          {info.get('fmu_log_lines', 0)} line(s) on /events"
            + (" (debug logging on)" if info.get("fmu_log") else " (warnings and errors)")
        )
    live = info.get("live")
    if live:
        lines.append(f"live view        {live['url']}: {len(live['clients'])} client(s)")
        for c in live["clients"]:
            lines.append(
                f"  {c['address']:<21} {c['sent']} message(s) sent, {c['dropped']} dropped"
                + (" (it read slower than the run)" if c["dropped"] else "")
                + ("; cut at the end with messages still on their way" if c.get("cut") else "")
                + (f"  [{', '.join(c['topics'])}]" if c["topics"] else "  [no subscription]")
            )
    if info.get("settle_time"):
        lines.append(f"settled          {info['settle_time']:.6g} s before the start (start = settle)")
    return "\n".join(lines)
