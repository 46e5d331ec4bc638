"""Real-time pacing accuracy (``amb-cosim run --realtime FACTOR``): how closely a paced run
follows the wall clock on this machine.

The shipped Lantto hammer system at a 100 us macro step (10 kHz, the controller sampled at the
step), paced so that each run takes about ``--seconds`` of wall time, at several factors. For each
it prints the wall time against the paced target, the overruns the pacer counted (points reached
more than max(one step, 5 ms) late) and the worst lateness. A shared machine shows its other
tenants here: these figures are printed, never asserted. Usage:

    python benchmarks/pacing_accuracy.py [--seconds 2] [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import tomllib
from pathlib import Path

import tomli_w

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.run import run_file

STEP = 1e-4  # [s]
FACTORS = (0.01, 0.1, 0.5)  # simulated seconds per wall second


def paced_run(folder: Path, factor: float, wall: float) -> dict:
    """One paced run of ``wall * factor`` simulated seconds; its summary."""
    doc = tomllib.loads((models.SHIPPED / "hammer.toml").read_text())
    doc["system"] = (models.SHIPPED / "system.ssd").as_posix()
    doc.update(stop_time=round(wall * factor / STEP) * STEP, step=STEP, realtime=factor)
    doc["parameters"].setdefault("controller", {})["Ts"] = STEP
    doc["events"] = []
    p = folder / "paced.toml"
    p.write_text(tomli_w.dumps(doc))
    summary, _ = run_file(p, folder / "paced.mcap", extensions=amb_extensions(), warn=None)
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="wall time of each paced run [s]")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    args = ap.parse_args()
    if args.quick:
        args.repeat = 1
        args.seconds = 0.5
    print(f"hammer system, {STEP * 1e6:.0f} us steps, about {args.seconds:g} s of wall time per run")
    print("| factor | points | wall time [s] | error vs paced [%] | overruns | worst lateness [ms] |")
    print("|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as d:
        for factor in FACTORS:
            for _ in range(args.repeat):
                s = paced_run(Path(d), factor, args.seconds)
                target = s["sim_time"] / factor
                print(
                    f"| {factor:g} | {s['steps']} | {s['wall_time']:.3f} | {100 * (s['wall_time'] / target - 1):+.2f} "
                    f"| {s['overruns']} | {1e3 * s['worst_lateness']:.2f} |"
                )


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
