"""Cost of evaluating one candidate design over an uncertainty set (what `amb-cosim tune` pays per
candidate), side by side:

* the loop set: what the controller sees of each point computed once, then per candidate one
  batched product, inverse and (where the peak can exceed 2.5) SVD over points x frequencies,
  and one batched eigenvalue problem per loop gain (`LoopSet`, the tuner's path);
* the same figures point by point through each point's own `LinearLoop` (`open_loop`,
  `sensitivity_sigma`, `poles`): what a search without the loop set would pay.

The set is the shipped tune file's (the Fig A4 set of Lantto 1999, 100 draws at 0 and 540 Hz),
on its 720-frequency grid, with the Eq 34 controller; stability at loop gains 0.5, 1, 2. One
process (the tuner spreads candidates over its workers). Usage:

    python benchmarks/tuning_speed.py [--repeat 3] [--points N] [--quick]
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from amb_cosim.components.analysis.margins import sensitivity_sigma
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.models import SHIPPED
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.tuning import execute
from amb_cosim.orchestrator.tuning.objective import FREQUENCIES_HZ
from amb_cosim.orchestrator.tuning.spec import read_tune

GAINS = (0.5, 1.0, 2.0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--points", type=int, default=0, help="use the first N points of the set (default: all)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
        a.points = 12
    tune = read_tune(SHIPPED / "tuning" / "eq34.toml")
    if a.points:
        tune = type(tune)(tune.file, tune.run, tune.doc, tune.points[: a.points])
    select, desc = execute.base_of(tune)
    t0 = time.perf_counter()
    loops = execute.loop_set(tune, select)
    built = time.perf_counter() - t0
    design = ControllerDesign.from_dict("eq34", desc["design_table"])
    w = 2 * np.pi * FREQUENCIES_HZ

    def batched():
        peaks = loops.sensitivity_peaks(design, floor=2.5)[:, 0]
        stable = [max(p.real.max() for p in loops.poles(design, g)) for g in GAINS]
        return peaks.max(), max(stable)

    def one_by_one():
        peaks, stable = [], []
        for loop, om, gain in zip(loops.loops, loops.omegas, loops.gains):
            lp = loop.with_controller(design)
            peaks.append(sensitivity_sigma(lp, om, w, "output", gain).max())
            stable.append(max(lp.poles(om, g * gain)[-1].real for g in GAINS))
        return max(peaks), max(stable)

    (pb, sb), (po, so) = batched(), one_by_one()
    tb, to = (min(timeit.repeat(fn, number=1, repeat=a.repeat)) for fn in (batched, one_by_one))
    print(f"set              {len(tune.points)} points, {len(w)} frequencies, loop gains {', '.join(map(str, GAINS))}")
    print(
        f"loops built      {built:.1f} s once (each point's loop from the run's FMUs), {loops._seen.nbytes / 1e6:.0f} MB kept"
    )
    print(
        f"worst sigma(S)   {pb:.4f} (loop set) / {po:.4f} (point by point); largest pole real part {sb:.3f} / {so:.3f} 1/s"
    )
    print(f"per candidate    loop set {tb:.3f} s, point by point {to:.3f} s: {to / tb:.1f} x")
    return 0


if __name__ == "__main__":
    exit_after(main)
