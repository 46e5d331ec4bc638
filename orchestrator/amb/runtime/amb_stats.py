"""Run statistics of AMB quantities, by the port convention: the peak |y| of every logged sensor
displacement ``y_*`` [m] and the time in saturation of every logged amplifier flag ``sat_*`` [s]
(logged samples with the flag set x the logging interval).

:class:`AmbStats` keeps them during a run (the engine adds its :meth:`~AmbStats.figures` to the
run's summary); :func:`recorded_figures` computes the same from a recording; :func:`format_figures`
is their part of the summary text.
"""

from __future__ import annotations

from pathlib import Path

from ...engine.observe.summary import Stats, StatsObserver, recorded_stats
from ...engine.readback.readback import read_signals


def _track(stats: Stats, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
    """The sensor displacements (peak) and saturation flags (time set) among ``names``."""
    out = []
    for i, n in enumerate(names):
        key = f"{instance}.{n}"
        if n.startswith("y_"):
            out.append((i, "peak", key))
            stats.peak.setdefault(key, 0.0)
        elif n.startswith("sat_"):
            out.append((i, "flag", key))
            stats.flag_time.setdefault(key, 0.0)
    return out


class AmbStats(StatsObserver):
    """Peak displacements and time in saturation of a run."""

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        return _track(self.stats, instance, names)

    def figures(self) -> dict:
        """{"peak": {"inst.y_*": [m]}, "sat_time": {"inst.sat_*": [s]}}."""
        return {"peak": dict(self.stats.peak), "sat_time": dict(self.stats.flag_time)}


def recorded_figures(path: Path | str, info: dict) -> dict:
    """:meth:`AmbStats.figures` of the recording ``path`` whose ``info`` (:func:`~...engine.readback.
    readback.info`) is given."""
    every = int(info["metadata"].get("run", {}).get("log_every", "1"))
    st = recorded_stats(read_signals(path), info["step"] * every, _track)
    return {"peak": st.peak, "sat_time": st.flag_time}


def format_figures(summary: dict) -> list[str]:
    """The summary text's lines of the figures: peaks in um, saturation times in ms."""
    lines = []
    if summary.get("peak"):
        lines.append("peak displacement")
        for k, v in summary["peak"].items():
            lines.append(f"  {k:<22} {v * 1e6:10.2f} um")
    if summary.get("sat_time"):
        lines.append("time in saturation")
        for k, v in summary["sat_time"].items():
            lines.append(f"  {k:<22} {v * 1e3:10.3f} ms")
    return lines
