"""One point of a sweep, as a Dask worker runs it: the base run with the point's values, the FMUs
the client built (materialized once per worker process), the requested figures, one row.

A point never raises: a run that stops on a limit or a non-finite output is ``diverged``, one
whose FMU or input fails is ``failed`` with the one-line reason, one that ends with an oscillation
that does not die out within the run is ``limit_cycle`` (:meth:`Figures.sustained`: make the run
long enough to tell a slow decay from a limit cycle); the sweep goes on either way.
"""

from __future__ import annotations

import fnmatch
import hashlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ..amb.runtime.extensions import amb_extensions
from ..engine.config.runfile import read_run
from ..engine.errors import FmuFailure, OutputFailure, UserError
from ..engine.observe.mcap_log import McapRecorder
from ..engine.observe.summary import StatsObserver
from ..engine.run import load
from .spec import DRAW, RUN_KEYS

#: the FMU files of a sweep on this worker: digest -> {instance: path}
_MATERIALIZED: dict[str, dict[str, Path]] = {}


def _scratch() -> str | None:
    """A Dask worker's own scratch folder (removed with the worker), or None (the temp folder)."""
    try:
        from distributed import get_worker

        return get_worker().local_directory
    except (ImportError, ValueError):  # not inside a Dask worker
        return None


def materialize(fmus: dict[str, tuple[str, bytes]]) -> dict[str, Path]:
    """{instance: local path} of the sweep's FMUs ({instance: (file name, bytes)} from the client),
    written once per process into a temporary folder (in a Dask worker: inside its scratch
    folder, which Dask removes with the worker)."""
    h = hashlib.sha256()
    for inst in sorted(fmus):
        h.update(inst.encode() + fmus[inst][0].encode() + hashlib.sha256(fmus[inst][1]).digest())
    key = h.hexdigest()[:16]
    if key not in _MATERIALIZED:
        d = Path(tempfile.mkdtemp(prefix=f"amb-cosim-sweep-{key}-", dir=_scratch()))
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
        if name == DRAW:
            continue
        if name in RUN_KEYS:
            setattr(cfg, name, RUN_KEYS[name](v))
        else:
            inst, par = name.split(".", 1)
            cfg.parameters.setdefault(inst, {})[par] = v
    return cfg


#: a run that ends without diverging is a limit cycle where some ``peak`` output, over the last
#: quarter of the run, swings (peak to peak) at least this fraction of its swing over the quarter
#: before ...
SUSTAINED = 0.9
#: ... and at least this fraction of the largest swing of any ``peak`` output over the whole run
#: (not the numerical dust of a channel the run never excites) ...
SIGNIFICANT = 0.01
#: ... and reverses direction at least this many times (each by more than a quarter of its swing
#: over the quarter before): an oscillation, not the slow creep of an integrator's mode
REVERSALS = 4


class Swing:
    """One output's swing over the run, its third and its last quarter, and its reversals in the
    last quarter (a peak detector whose hysteresis is a quarter of the third quarter's swing)."""

    def __init__(self, quarters: tuple[float, float]):
        self.quarters = quarters
        self.lo, self.hi = [np.inf] * 3, [-np.inf] * 3  # run, third quarter, last quarter
        self.reversals, self._extreme, self._direction = 0, None, 0

    def add(self, ts: np.ndarray, vs: np.ndarray) -> None:
        """Points at times ``ts`` [s] with values ``vs`` (in time order)."""
        masks = (slice(None), (ts >= self.quarters[0]) & (ts < self.quarters[1]), ts >= self.quarters[1])
        for k, m in enumerate(masks):
            part = vs[m]
            if part.size:
                self.lo[k], self.hi[k] = min(self.lo[k], float(part.min())), max(self.hi[k], float(part.max()))
        band = 0.25 * self.swing(1)
        for v in vs[masks[2]].tolist():
            if self._extreme is None:
                self._extreme = v
            elif (v - self._extreme) * (self._direction or 1) > 0 and self._direction:
                self._extreme = v  # further the same way
            elif abs(v - self._extreme) > band:
                self.reversals += self._direction != 0
                self._direction, self._extreme = (1 if v > self._extreme else -1), v

    def swing(self, k: int) -> float:
        """Peak to peak over the run (k = 0), its third (1) or its last quarter (2)."""
        return self.hi[k] - self.lo[k] if self.hi[k] >= self.lo[k] else 0.0


class Figures(StatsObserver):
    """Peak |x| and saturation time of the outputs matching the sweep's patterns, over the logged
    points (the run statistics' arithmetic, on the sweep's choice of outputs), and the swing of
    each ``peak`` output (:class:`Swing`; :meth:`sustained`: the limit-cycle verdict)."""

    def __init__(self, peak: list[str], saturation: list[str]):
        self.patterns = (("peak", peak), ("flag", saturation))

    def start(self, run) -> None:
        super().start(run)
        t_end = run.t0 + run.h * run.nsteps
        quarters = (run.t0 + 0.5 * (t_end - run.t0), run.t0 + 0.75 * (t_end - run.t0))
        self._peak_keys = [key for _, tr in self._tracked for _, kind, key in tr if kind == "peak"]
        self._swing = {key: Swing(quarters) for key in self._peak_keys}
        self._pending: list[tuple[float, list[float]]] = []

    def sample(self, t: float, k: int) -> None:
        super().sample(t, k)  # one point (the Python loop): kept, handed on in blocks
        self._pending.append((t, [float(buf[i]) for buf, tr in self._tracked for i, kind, _ in tr if kind == "peak"]))
        if len(self._pending) >= 4096:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            ts = np.array([t for t, _ in self._pending])
            vals = np.array([v for _, v in self._pending])
            for col, key in enumerate(self._peak_keys):
                self._swing[key].add(ts, vals[:, col])
            self._pending = []

    def sample_rows(self, ts, ks, rows, column) -> None:
        super().sample_rows(ts, ks, rows, column)
        self._flush()
        ts = np.asarray(ts, float)
        for buf, tr in self._tracked:
            c0 = column(buf)
            for i, kind, key in tr:
                if kind == "peak":
                    self._swing[key].add(ts, rows[:, c0 + i])

    def sustained(self) -> str | None:
        """The limit-cycle verdict of the run (:func:`sustained`)."""
        self._flush()
        return sustained(self._swing)

    def track(self, instance: str, names: list[str]) -> list[tuple[int, str, str]]:
        out = []
        for i, n in enumerate(names):
            full = f"{instance}.{n}"
            for kind, pats in self.patterns:
                if any(fnmatch.fnmatchcase(full, p) for p in pats):
                    (self.stats.peak if kind == "peak" else self.stats.flag_time).setdefault(full, 0.0)
                    out.append((i, kind, full))
        return out

    @property
    def values(self) -> dict[str, float]:
        """{"peak.<instance.output>": [unit], "saturation_time.<instance.output>": [s]}."""
        return {
            **{f"peak.{k}": v for k, v in self.stats.peak.items()},
            **{f"saturation_time.{k}": v for k, v in self.stats.flag_time.items()},
        }


def sustained(swings: dict[str, Swing]) -> str | None:
    """The first output whose oscillation does not die out within the run (see :data:`SUSTAINED`,
    :data:`SIGNIFICANT`, :data:`REVERSALS`), with its figures, or None."""
    largest = max((s.swing(0) for s in swings.values()), default=0.0)
    for key, s in swings.items():
        last, third = s.swing(2), s.swing(1)
        if largest > 0.0 and last >= SIGNIFICANT * largest and last >= SUSTAINED * third and s.reversals >= REVERSALS:
            return (
                f"{key} still swings {last:.3g} peak to peak in the last quarter of the run "
                f"({third:.3g} in the quarter before, {s.swing(0):.3g} over the run; {s.reversals} reversals)"
            )
    return None


def log_patterns(patterns: list[str]) -> dict[str, list[str]]:
    """{instance: [variable patterns]} of ``instance.variable`` patterns (the run logs only these)."""
    out: dict[str, list[str]] = {}
    for p in patterns:
        inst, _, var = p.partition(".")
        out.setdefault(inst, []).append(var or "*")
    return out


def run_point(
    run: str,
    index: int,
    values: dict,
    peak: list[str],
    saturation: list[str],
    fmus: dict[str, tuple[str, bytes]],
    mcap_dir: str | None,
    analysis: bool = False,
    external_fmus: bool = False,
) -> dict:
    """The row of one point: index, values, status, reason, wall time [s], the figures, and the
    MCAP file (if ``mcap_dir``: written there as ``point_<index>.mcap``); with ``analysis`` the
    point's linear analysis (:mod:`.analysis`; its sensitivity curves under ``_sigma``; its loop from
    the system's own FMUs, ``external_fmus`` as in :func:`~amb_cosim.orchestrator.engine.run.load`)."""
    row = {"index": index, **values, "status": "ok", "reason": "", "wall_time": 0.0}
    t0 = time.perf_counter()
    mcap = Path(mcap_dir) / f"point_{index}.mcap" if mcap_dir else None
    try:
        cfg = configure(Path(run), values)
        if peak or saturation:
            cfg.log_variables = log_patterns(peak + saturation)
        figures = Figures(peak, saturation)
        sim = load(cfg, swap=materialize(fmus), extensions=amb_extensions(), reuse=True)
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
        elif (cycle := figures.sustained()) is not None:
            row["status"], row["reason"] = "limit_cycle", cycle
    except (UserError, FmuFailure, OutputFailure, RuntimeError, ValueError, OSError) as e:
        row["status"], row["reason"] = "failed", " ".join(str(e).split())
    row["wall_time"] = time.perf_counter() - t0
    if analysis:
        from .analysis import point_analysis

        try:
            figures, row["_sigma"] = point_analysis(run, values, external_fmus)
            row.update(figures)
        except (UserError, RuntimeError, ValueError, OSError, np.linalg.LinAlgError) as e:
            row["analysis.error"] = " ".join(str(e).split())
    row["worker_pid"] = os.getpid()
    return row
