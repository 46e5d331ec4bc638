"""One point of a sweep, as a Dask worker runs it: the base run with the point's values, the FMUs
the client built (materialized once per worker process), the requested figures, one row.

A point never raises: a run that stops on a limit or a non-finite output is ``diverged``, one
whose FMU or input fails is ``failed`` with the one-line reason; the sweep goes on either way.
"""
from __future__ import annotations

import fnmatch
import hashlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ..amb.extensions import amb_extensions
from ..engine.errors import FmuFailure, OutputFailure, UserError
from ..engine.mcap_log import McapRecorder
from ..engine.run import load
from ..engine.runfile import read_run
from ..engine.summary import StatsObserver
from .spec import RUN_KEYS

#: the FMU files of a sweep on this worker: digest -> {instance: path}
_MATERIALIZED: dict[str, dict[str, Path]] = {}


def materialize(fmus: dict[str, tuple[str, bytes]]) -> dict[str, Path]:
    """{instance: local path} of the sweep's FMUs ({instance: (file name, bytes)} from the client),
    written once per process into a temporary folder."""
    h = hashlib.sha256()
    for inst in sorted(fmus):
        h.update(inst.encode() + fmus[inst][0].encode() + hashlib.sha256(fmus[inst][1]).digest())
    key = h.hexdigest()[:16]
    if key not in _MATERIALIZED:
        d = Path(tempfile.mkdtemp(prefix=f"amb-cosim-sweep-{key}-"))
        paths = {}
        for inst, (name, data) in fmus.items():
            p = d / inst / name
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
            paths[inst] = p
        _MATERIALIZED[key] = paths
    return _MATERIALIZED[key]


def configure(run: Path, values: dict):
    """The base run's configuration with a point's values set (run-file keys or instance.parameter)."""
    cfg = read_run(run)
    for name, v in values.items():
        if name in RUN_KEYS:
            setattr(cfg, name, RUN_KEYS[name](v))
        else:
            inst, par = name.split(".", 1)
            cfg.parameters.setdefault(inst, {})[par] = v
    return cfg


class Figures(StatsObserver):
    """Peak |x| and saturation time of the outputs matching the sweep's patterns, over the logged
    points (the run statistics' arithmetic, on the sweep's choice of outputs)."""

    def __init__(self, peak: list[str], saturation: list[str]):
        self.patterns = (("peak", peak), ("sat", saturation))

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        out = []
        for i, n in enumerate(names):
            full = f"{instance}.{n}"
            for kind, pats in self.patterns:
                if any(fnmatch.fnmatchcase(full, p) for p in pats):
                    (self.stats.peak if kind == "peak" else self.stats.sat_time).setdefault(full, 0.0)
                    out.append((i, kind, full))
        return out

    @property
    def values(self) -> dict[str, float]:
        """{"peak.<instance.output>": [unit], "saturation_time.<instance.output>": [s]}."""
        return {**{f"peak.{k}": v for k, v in self.stats.peak.items()},
                **{f"saturation_time.{k}": v for k, v in self.stats.sat_time.items()}}


def log_patterns(patterns: list[str]) -> dict[str, list[str]]:
    """{instance: [variable patterns]} of ``instance.variable`` patterns (the run logs only these)."""
    out: dict[str, list[str]] = {}
    for p in patterns:
        inst, _, var = p.partition(".")
        out.setdefault(inst, []).append(var or "*")
    return out


def run_point(run: str, index: int, values: dict, peak: list[str], saturation: list[str],
              fmus: dict[str, tuple[str, bytes]], mcap_dir: str | None, analysis: bool = False) -> dict:
    """The row of one point: index, values, status, reason, wall time [s], the figures, and the
    MCAP file (if ``mcap_dir``: written there as ``point_<index>.mcap``); with ``analysis`` the
    point's linear analysis (:mod:`.analysis`; its sensitivity curves under ``_sigma``)."""
    row = {"index": index, **values, "status": "ok", "reason": "", "wall_time": 0.0}
    t0 = time.perf_counter()
    mcap = Path(mcap_dir) / f"point_{index}.mcap" if mcap_dir else None
    try:
        cfg = configure(Path(run), values)
        if peak or saturation:
            cfg.log_variables = log_patterns(peak + saturation)
        figures = Figures(peak, saturation)
        sim = load(cfg, swap=materialize(fmus), extensions=amb_extensions())
        try:
            observers = [figures] + ([McapRecorder(mcap, encoding=cfg.log_encoding)] if mcap else [])
            res = sim.run(observers)
        finally:
            sim.system.close()
        row.update(figures.values)
        if res.status == "diverged":
            row["status"], row["reason"] = "diverged", res.message
        elif res.status != "ok":
            row["status"], row["reason"] = "failed", res.message
    except (UserError, FmuFailure, OutputFailure, RuntimeError, ValueError, OSError) as e:
        row["status"], row["reason"] = "failed", " ".join(str(e).split())
    row["wall_time"] = time.perf_counter() - t0
    if analysis:
        from .analysis import point_analysis
        try:
            figures, row["_sigma"] = point_analysis(run, values)
            row.update(figures)
        except (UserError, RuntimeError, ValueError, OSError, np.linalg.LinAlgError) as e:
            row["analysis.error"] = " ".join(str(e).split())
    row["worker_pid"] = os.getpid()
    return row
