"""Sweep throughput on Dask: 200 hammer points on 1 and 2 local workers against a plain loop.

The shipped hammer (10 us steps, levitated, 2.5 N s at the 1-end, linear actuator) over 0.05 s per
point, 200 loop gains from 0.5 to 2.5, our native FMUs, peaks of rotor.y_* and saturation times
of actuator.sat_* per point, no MCAP kept. Measured, in one run:

* loop      : the 200 points one after another in this process (``run_point``, no Dask), their
  rows into a journal, then the same table and pictures as a sweep's (``finish_sweep``);
* 1 worker  : ``run_sweep`` on a LocalCluster of one worker process (cluster start included);
* 2 workers : the same on two;
* 2 workers, batch 10: the same with 10 points per Dask task (``--batch 10``);
* 2 workers, batch 10, running cluster: the same on a cluster of two workers that is already
  running and has run a sweep of the same system (``--scheduler ADDRESS``: a cluster kept for
  many sweeps), so that neither process start nor the workers' first imports are in the time.

Prints wall times, points per second, the speed-up, the Dask overhead per point (1 worker against
the loop), and checks that all three give the same rows. Usage:

    python benchmarks/sweep_speed.py [--points 200] [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np
from dask.distributed import LocalCluster

from amb_cosim.models import SHIPPED
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.sweeps.execute import finish_sweep, run_sweep, system_fmus
from amb_cosim.orchestrator.sweeps.point import run_point
from amb_cosim.orchestrator.sweeps.spec import read_sweep
from amb_cosim.orchestrator.sweeps.table import Results

FIGURES = ("status", "peak.rotor.y_1x", "peak.rotor.y_2x", "saturation_time.actuator.sat_1x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.points = 24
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
        warm = Results(tmp / "warm-loop", dataclasses.replace(sw, points=sw.points[:4]))
        for i, p in enumerate(sw.points[:4]):  # and the first imports of a point and of the pictures
            warm.append(run_point(str(sw.run), i, p, sw.peak, sw.saturation_time, fmus, None))
        finish_sweep(warm.sweep, warm)
        t0 = time.perf_counter()
        loop = [run_point(str(sw.run), i, p, sw.peak, sw.saturation_time, fmus, None) for i, p in enumerate(sw.points)]
        journal = Results(tmp / "loop", sw)
        for row in loop:
            journal.append(row)
        finish_sweep(sw, journal)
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
        key = "2 workers x10, running cluster"
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            warm = dataclasses.replace(sw, points=sw.points[:4])  # the workers' first points before the clock
            run_sweep(warm, tmp / "warm", scheduler=cluster.scheduler_address, progress=False, batch=2)
            t0 = time.perf_counter()
            res = run_sweep(sw, tmp / "running", scheduler=cluster.scheduler_address, progress=False, batch=10)
            walls[key] = time.perf_counter() - t0
            phases[key] = (2, res["start_seconds"], res["points_seconds"])
            tables[key] = Results(tmp / "running", sw).finished()
    in_point = float(np.mean([r["wall_time"] for r in loop]))
    print(f"{a.points} hammer points of 0.05 s (5000 steps of 10 us), native FMUs, linear actuator")
    print(f"mean time inside a point (load, initialize, run, close): {in_point * 1e3:.1f} ms")
    print(f"{'variant':<32}{'wall [s]':>10}{'points/s':>10}{'vs 1 worker':>12}{'vs loop':>9}")
    for k, w in walls.items():
        print(f"{k:<32}{w:>10.2f}{a.points / w:>10.1f}{walls['1 worker'] / w:>12.2f}{walls['loop'] / w:>9.2f}")
    for k, (n, start, pts) in phases.items():
        print(
            f"{k}: cluster {'connection' if 'running' in k else 'start'} and FMU shipping {start:.2f} s, "
            f"points {pts:.2f} s: {(pts * n / a.points - in_point) * 1e3:.1f} ms of Dask overhead per point and worker"
        )
    ref = tables["loop"]
    for k, t in tables.items():
        same = all(all(t[i].get(c) == ref[i].get(c) for c in FIGURES) for i in ref)
        print(f"rows of {k:<14} equal the loop's: {same}")
        assert same, k


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
