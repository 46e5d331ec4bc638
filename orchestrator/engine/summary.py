"""Run statistics shared by the live run and the read-back of an MCAP file.

Peak displacement: the largest |value| of every logged ``y_*`` signal (sensor displacements,
by the port convention). Time in saturation: the logged time during which ``sat_*`` = 1,
counted as (number of logged samples with the flag set) x (logging interval).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np

from .observer import Observer, RunInfo, RunResult


@dataclass
class Stats:
    dt_log: float                                   # logging interval [s]
    peak: dict[str, float] = field(default_factory=dict)       # "inst.y_1x" -> max |y| [m]
    sat_time: dict[str, float] = field(default_factory=dict)   # "inst.sat_1x" -> [s]
    samples: int = 0

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        """Which of ``names`` are tracked: [(index, kind, key)]."""
        out = []
        for i, n in enumerate(names):
            if n.startswith("y_"):
                out.append((i, "peak", f"{instance}.{n}"))
                self.peak.setdefault(f"{instance}.{n}", 0.0)
            elif n.startswith("sat_"):
                out.append((i, "sat", f"{instance}.{n}"))
                self.sat_time.setdefault(f"{instance}.{n}", 0.0)
        return out

    def update(self, tracked: list[tuple[int, str, str]], values) -> None:
        for i, kind, key in tracked:
            v = values[i]
            if kind == "peak":
                if abs(v) > self.peak[key]:
                    self.peak[key] = abs(v)
            elif v >= 0.5:
                self.sat_time[key] += self.dt_log


class StatsObserver(Observer):
    """Keeps :class:`Stats` of the logged samples during a run."""

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        """Which of an instance's logged ``names`` get figures: [(index, "peak" | "sat", key)]
        (here :meth:`Stats.track`'s y_* and sat_*)."""
        return self.stats.track(instance, names)

    def start(self, run: RunInfo) -> None:
        self.stats = Stats(dt_log=run.log_interval)
        self._tracked = []
        for ch in run.channels:
            tr = self.track(ch.instance, ch.names)
            if tr:
                self._tracked.append((ch.buffer, [(ch.index[i], kind, key) for i, kind, key in tr]))

    def sample(self, t: float, k: int) -> None:
        for buf, tr in self._tracked:
            self.stats.update(tr, buf)
        self.stats.samples += 1

    def sample_rows(self, ts, ks, rows, column) -> None:
        """A block of points at once: the same peaks, and the same sums of the logging interval."""
        st = self.stats
        for buf, tr in self._tracked:
            c0 = column(buf)
            for i, kind, key in tr:
                col = rows[:, c0 + i]
                if kind == "peak":
                    st.peak[key] = max(st.peak[key], float(np.max(np.abs(col))))
                else:
                    for _ in range(int(np.count_nonzero(col >= 0.5))):
                        st.sat_time[key] += st.dt_log        # added one by one, as per point
        st.samples += len(ts)


class Progress(Observer):
    """A tqdm progress bar of simulated time on a terminal (stderr), refreshed at most 10 times a second."""

    def __init__(self, stream=sys.stderr):
        self.stream = stream

    def start(self, run: RunInfo) -> None:
        from tqdm import tqdm
        self._bar = tqdm(total=max(run.nsteps, 1), file=self.stream, unit="step", mininterval=0.1,
                         leave=False, dynamic_ncols=True)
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
            print(f"[{t:.9g} s] {origin['name']} {origin['category'] or '-'} {origin['status']}: {message}",
                  file=self.stream)


def format_summary(info: dict) -> str:
    """One screen of text from a summary dict (see :func:`.run.summary_dict`)."""
    lines = [
        f"status           {info['status']}" + (f"  ({info['message']})" if info.get("message") else ""),
        f"simulated        {info['sim_time']:.6g} s in {info['steps']} steps of {info['step']:.3g} s",
    ]
    if info.get("wall_time") is not None:
        lines.append(f"wall time        {info['wall_time']:.3f} s   real-time factor {info['real_time_factor']:.3g} "
                     f"({'faster' if info['real_time_factor'] >= 1 else 'slower'} than real time)")
    if info.get("loop"):
        lines.append(f"stepping loop    {info['loop']}")
    if info.get("realtime"):
        lines.append(f"real time        paced x{info['realtime']:g}: {info['overruns']} overrun(s)"
                     + (f", worst {info['worst_lateness'] * 1e3:.3g} ms late" if info["overruns"] else ""))
    if info.get("fmu_log_lines") or info.get("fmu_log"):
        lines.append(f"FMU log          {info.get('fmu_log_lines', 0)} line(s) on /events"
                     + (" (debug logging on)" if info.get("fmu_log") else " (warnings and errors)"))
    if info.get("settle_time"):
        lines.append(f"settled          {info['settle_time']:.6g} s before the start (start = settle)")
    if info["peak"]:
        lines.append("peak displacement")
        for k, v in info["peak"].items():
            lines.append(f"  {k:<22} {v * 1e6:10.2f} um")
    if info["sat_time"]:
        lines.append("time in saturation")
        for k, v in info["sat_time"].items():
            lines.append(f"  {k:<22} {v * 1e3:10.3f} ms")
    return "\n".join(lines)
