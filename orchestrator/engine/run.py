"""Run a run file end to end: load, initialize, step, record, summarize.

The engine runs anyone's FMUs as they are. What an application adds (the AMB layer: where our
own FMUs come from, the ``levitated`` start, saturation and contact events) comes in as
:class:`Extensions`.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from .errors import UserError
from .master import Initializer, Simulation
from .mcap_log import McapRecorder
from .observer import Observer, RunResult
from .runfile import RunConfig, read_run
from .ssp import read_ssd
from .summary import StatsObserver
from .system import Resolver, System


@dataclass(frozen=True)
class Extensions:
    """What an application adds to the engine; every part is optional."""

    resolve: Resolver | None = None                                  # FMUs whose source is not a file
    initializers: Mapping[str, Initializer] = field(default_factory=dict)   # start = "<name>"
    observers: Callable[[], list[Observer]] = list                   # extra observers of every run


def summary_dict(cfg: RunConfig, result: RunResult, stats, settle_time: float = 0.0) -> dict:
    return {"status": result.status, "message": result.message, "steps": result.steps,
            "step": cfg.step, "sim_time": result.sim_time, "wall_time": result.wall_time,
            "real_time_factor": result.real_time_factor, "peak": dict(stats.peak),
            "sat_time": dict(stats.sat_time), "settle_time": settle_time}


def load(cfg: RunConfig, swap: dict[str, Path] | None = None, extensions: Extensions = Extensions(),
         strict: bool = False) -> Simulation:
    """Load the system of ``cfg`` and return an initialized :class:`Simulation`.

    ``swap`` (instance -> FMU path) replaces components over the run file's ``[swap]``;
    ``strict`` refuses bindings and run parameters a swapped-in FMU does not have.
    """
    structure = read_ssd(cfg.system)
    system = System(structure, resolve=extensions.resolve, swap={**cfg.swap, **(swap or {})},
                    allow_loops=cfg.coupling == "jacobi" or cfg.algebraic_loops == "iterate", strict=strict)
    try:
        sim = Simulation(system, cfg, extensions.initializers)
        sim.initialize()
    except BaseException:
        system.close()
        raise
    return sim


def run_file(run: Path | str, output: Path | str | None = None, observers: list[Observer] = (),
             swap: dict[str, Path] | None = None, extensions: Extensions = Extensions(),
             strict: bool = False, start: str | None = None, warn=sys.stderr) -> tuple[dict, Path]:
    """Run ``run`` (a run TOML) and write its MCAP; returns (summary dict, MCAP path).

    ``start`` overrides the run file's ``start`` (e.g. ``"settle"`` for a swapped-in FMU).
    Warnings (e.g. dropped bindings of a swapped-in FMU) go to ``warn`` (a text stream, or None)
    and onto the recording's event channel.
    """
    cfg = read_run(run)
    if start is not None:
        cfg.start = start
    out = Path(output) if output else (cfg.output or Path(Path(run).stem + ".mcap"))
    sim = load(cfg, swap=swap, extensions=extensions, strict=strict)
    if warn is not None:
        for w in sim.warnings:
            print(f"amb-cosim: warning: {w}", file=warn)
    stats = StatsObserver()
    try:
        result = sim.run([McapRecorder(out), stats, *extensions.observers(), *observers])
    finally:
        sim.system.close()
    if result.status == "error":
        raise UserError(f"run failed: {result.message} (partial recording in {out})")
    return summary_dict(cfg, result, stats.stats, sim.settle_time), out
