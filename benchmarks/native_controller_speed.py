"""A native (C) controller FMU against its pythonfmu twin, measured side by side in one run.

The Wie-Bernstein benchmark system (models/wie_bernstein: the pythonfmu plant FMU and the 15-state
two-loop controller, 30 s at 1 ms, every output logged) is run alternately with the controller
FMU built from the machine's design file (pythonfmu) and with its native export swapped in;
prints the best wall time per step of each, the ratio, and the largest difference of the
recorded signals. Usage:

    python benchmarks/native_controller_speed.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from amb_cosim import models
from amb_cosim.fmus.packaging.export_controller import export_design_file
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.readback.readback import read_signals
from amb_cosim.orchestrator.engine.run import run_file


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant, interleaved (the best is printed)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    m = models.machine(models.DATA / "wie_bernstein")
    run = m.folder / "impulse.toml"
    best, signals = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        native = export_design_file(m.files["design"], tmp / "Native.fmu", native=True)
        for variant in ["pythonfmu", "native"] * a.repeat:
            swap = {"controller": native} if variant == "native" else None
            t0 = time.perf_counter()
            summary, out = run_file(run, tmp / f"{variant}.mcap", swap=swap, extensions=amb_extensions(), warn=None)
            wall = time.perf_counter() - t0
            best[variant] = min(wall, best.get(variant, wall))
            signals[variant] = read_signals(out)
    steps = summary["steps"]
    print(f"Wie-Bernstein impulse, {steps} steps of 1 ms, plant FMU (pythonfmu) + 15-state controller FMU")
    for v, w in best.items():
        print(f"  controller {v:<10} {w:6.2f} s  {w / steps * 1e6:7.1f} us/step")
    print(
        f"  ratio pythonfmu / native: {best['pythonfmu'] / best['native']:.2f} (the whole loop; the plant is still Python)"
    )
    diff = max(
        float(np.max(np.abs(signals["native"][t][k] - v)) / max(float(np.max(np.abs(v))), 1e-300))
        for t, sig in signals["pythonfmu"].items()
        for k, v in sig.items()
        if k != "t"
    )
    print(f"  largest difference of a recorded signal: {diff:.2g} of its peak")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
