"""Runs of a benchmark: a machine's run file with parameters changed per case, co-simulated with
our FMUs into one MCAP per case and read back."""

from __future__ import annotations

from pathlib import Path

from ..amb.runtime.extensions import amb_extensions
from ..engine.config.runfile import Event, RunConfig
from ..engine.readback.readback import read_signals
from ..engine.run import run_config


def run_case(cfg: RunConfig, mcap: Path, fmi: int = 2, swap: dict[str, Path] | None = None) -> tuple[dict, dict]:
    """(summary, signals by topic) of ``cfg`` run into ``mcap``."""
    summary, _ = run_config(cfg, mcap, swap=swap, extensions=amb_extensions(fmi), warn=None)
    return summary, read_signals(mcap)


def impulse_on(cfg: RunConfig, instance: str, variable: str) -> Event:
    """The run's impulse event on ``instance.variable``."""
    for e in cfg.events:
        if e.kind == "impulse" and (e.instance, e.variable) == (instance, variable):
            return e
    raise ValueError(f"{cfg.file}: no impulse event on {instance}.{variable}")
