"""Sweep throughput on Dask: 200 hammer points on 1 and 2 local workers against a plain loop.

The shipped hammer (10 us steps, levitated, 2.5 N s at the 1-end, linear actuator) over 0.05 s per
point, 200 loop gains from 0.5 to 2.5, our native FMUs, peaks of rotor.y_* and saturation times
of actuator.sat_* per point, no MCAP kept. Measured, in one run:

* loop      : the 200 points one after another in this process (``run_point``, no Dask);
* 1 worker  : ``run_sweep`` on a LocalCluster of one worker process (cluster start included);
* 2 workers : the same on two;
* 2 workers, batch 10: the same with 10 points per Dask task (``--batch 10``).

Prints wall times, points per second, the speed-up, the Dask overhead per point (1 worker against
the loop), and checks that all three give the same rows. Usage:

    python benchmarks/sweep_speed.py [--points 200]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from amb_cosim.models import SHIPPED
from amb_cosim.orchestrator.sweeps.execute import run_sweep, system_fmus
from amb_cosim.orchestrator.sweeps.point import run_point
from amb_cosim.orchestrator.sweeps.spec import read_sweep
from amb_cosim.orchestrator.sweeps.table import Results

FIGURES = ("status", "peak.rotor.y_1x", "peak.rotor.y_2x", "saturation_time.actuator.sat_1x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=200)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        f = tmp / "bench.toml"
        gains = ", ".join(repr(float(g)) for g in np.linspace(0.5, 2.5, a.points))
        f.write_text(
            f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\nnative = true\n[parameters]\n'
            f'"actuator.linear" = [true]\n"stop_time" = [0.05]\n"controller.gain" = [{gains}]\n'
            '[outputs]\npeak = ["rotor.y_*"]\nsaturation_time = ["actuator.sat_*"]\n'
        )
        sw = read_sweep(f)
        fmus = system_fmus(sw)  # built (if needed) outside the timing
        t0 = time.perf_counter()
        loop = [run_point(str(sw.run), i, p, sw.peak, sw.saturation_time, fmus, None) for i, p in enumerate(sw.points)]
        walls = {"loop": time.perf_counter() - t0}
        tables = {"loop": {r["index"]: r for r in loop}}
        phases = {}
        for n, batch in ((1, 1), (2, 1), (2, 10)):
            key = f"{n} worker{'s' if n > 1 else ''}" + (f" x{batch}" if batch > 1 else "")
            t0 = time.perf_counter()
            res = run_sweep(sw, tmp / f"w{n}b{batch}", workers=n, progress=False, batch=batch)
            walls[key] = time.perf_counter() - t0
            phases[key] = (n, res["start_seconds"], res["points_seconds"])
            tables[key] = Results(tmp / f"w{n}b{batch}", sw).finished()
    in_point = float(np.mean([r["wall_time"] for r in loop]))
    print(f"{a.points} hammer points of 0.05 s (5000 steps of 10 us), native FMUs, linear actuator")
    print(f"mean time inside a point (load, initialize, run, close): {in_point * 1e3:.1f} ms")
    print(f"{'variant':<16}{'wall [s]':>10}{'points/s':>10}{'speed-up':>10}")
    for k, w in walls.items():
        print(f"{k:<16}{w:>10.2f}{a.points / w:>10.1f}{walls['1 worker'] / w:>10.2f}")
    for k, (n, start, pts) in phases.items():
        print(
            f"{k}: cluster start and FMU shipping {start:.2f} s, points {pts:.2f} s: "
            f"{(pts * n / a.points - in_point) * 1e3:.1f} ms of Dask overhead per point and worker"
        )
    ref = tables["loop"]
    for k, t in tables.items():
        same = all(all(t[i].get(c) == ref[i].get(c) for c in FIGURES) for i in ref)
        print(f"rows of {k:<14} equal the loop's: {same}")
        assert same, k


if __name__ == "__main__":
    main()
