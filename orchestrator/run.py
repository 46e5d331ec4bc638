"""Run a run file end to end: load, initialize, step, record, summarize."""
from __future__ import annotations

import os
from pathlib import Path

from .errors import UserError
from .flag_events import FlagEvents
from .master import Observer, RunResult, Simulation
from .mcap_log import McapRecorder
from .runfile import RunConfig, read_run
from .ssp import read_ssd
from .summary import StatsObserver
from .system import System

DEFAULT_FMU_DIR = {2: Path("build") / "fmus", 3: Path("build") / "fmus3"}
FMU_DIR_VARIABLE = {2: "AMB_COSIM_FMU_DIR", 3: "AMB_COSIM_FMU3_DIR"}


def fmu_dir(fmi: int = 2) -> Path:
    """Where our built FMUs live: $AMB_COSIM_FMU_DIR or ./build/fmus (FMI 3.0:
    $AMB_COSIM_FMU3_DIR or ./build/fmus3)."""
    return Path(os.environ.get(FMU_DIR_VARIABLE[fmi], DEFAULT_FMU_DIR[fmi]))


def ensure_fmus(directory: Path | None = None, quiet: bool = True, fmi: int = 2) -> Path:
    """Build our FMUs (FMI ``fmi``) into ``directory`` unless they are there and current."""
    from fmus.build import build, up_to_date
    d = Path(directory or fmu_dir(fmi))
    if not up_to_date(d, fmi=fmi):
        if not quiet:
            print(f"building FMI {fmi}.0 FMUs into {d} ...", flush=True)
        build(d, fmi=fmi)
    return d


def summary_dict(cfg: RunConfig, result: RunResult, stats) -> dict:
    return {"status": result.status, "message": result.message, "steps": result.steps,
            "step": cfg.step, "sim_time": result.sim_time, "wall_time": result.wall_time,
            "real_time_factor": result.real_time_factor, "peak": dict(stats.peak),
            "sat_time": dict(stats.sat_time)}


def load(cfg: RunConfig, swap: dict[str, Path] | None = None, fmus: Path | None = None) -> Simulation:
    """Load the system of ``cfg`` and return an initialized :class:`Simulation`.

    ``swap`` (instance -> FMU path) replaces components over the run file's ``[swap]``.
    """
    structure = read_ssd(cfg.system)
    system = System(structure, fmu_dir=fmus or ensure_fmus(), swap={**cfg.swap, **(swap or {})},
                    allow_loops=cfg.coupling == "jacobi" or cfg.algebraic_loops == "iterate")
    try:
        sim = Simulation(system, cfg)
        sim.initialize()
    except BaseException:
        system.close()
        raise
    return sim


def run_file(run: Path | str, output: Path | str | None = None, observers: list[Observer] = (),
             swap: dict[str, Path] | None = None, fmus: Path | None = None) -> tuple[dict, Path]:
    """Run ``run`` (a run TOML) and write its MCAP; returns (summary dict, MCAP path)."""
    cfg = read_run(run)
    out = Path(output) if output else (cfg.output or Path(Path(run).stem + ".mcap"))
    sim = load(cfg, swap=swap, fmus=fmus)
    stats = StatsObserver()
    try:
        result = sim.run([McapRecorder(out), stats, FlagEvents(), *observers])
    finally:
        sim.system.close()
    if result.status == "error":
        raise UserError(f"run failed: {result.message} (partial recording in {out})")
    return summary_dict(cfg, result, stats.stats), out
