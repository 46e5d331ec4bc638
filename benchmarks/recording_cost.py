"""What recording costs beside stepping: the shipped hammer logged, unlogged, and against a C loop.

The shipped hammer (models/lantto/hammer.toml: 0.3 s at 10 us, nonlinear actuator, native FMUs,
compiled loop), in one process, interleaved, the best of ``--repeat``:

* ``unlogged``: no observer at all (the stepping alone);
* ``logged``: as ``amb-cosim run`` records it: the MCAP recorder (every output, CDR) with the
  flag events and the run statistics;
* ``nothing logged``: the same observers with ``[log] variables = {}``;
* ``C loop``: a C program of the same size, compiled here: a dense 44-state discrete linear
  system (the size of the hammer's linear closed loop) stepped per point, writing the same
  number of doubles per point as the recording holds (time and values of every channel) to a
  file with ``fwrite``. It is the cost of stepping and writing the bytes, without MCAP.

Prints microseconds per point and the ratios; checks the logged recording holds every point.
Usage:

    python benchmarks/recording_cost.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
from amb_cosim.orchestrator.engine.run import load

C_LOOP = r"""
#include <stdio.h>
#include <stdlib.h>
#define NX 44
int main(int argc, char **argv) {
    long n = atol(argv[1]), m = atol(argv[2]);
    static double a[NX][NX], x[NX], y[NX];
    double *row = calloc(m, sizeof(double));
    for (int i = 0; i < NX; i++) { x[i] = 1e-3 * (i + 1); for (int j = 0; j < NX; j++) a[i][j] = (i == j ? 0.9 : 1e-4 * ((i * 7 + j * 3) % 11 - 5)); }
    FILE *f = fopen(argv[3], "wb");
    for (long k = 0; k < n; k++) {
        for (int i = 0; i < NX; i++) { double s = 0; for (int j = 0; j < NX; j++) s += a[i][j] * x[j]; y[i] = s; }
        for (int i = 0; i < NX; i++) x[i] = y[i] + 1e-6;
        row[0] = k * 1e-5;
        for (long j = 1; j < m; j++) row[j] = x[j % NX];
        fwrite(row, sizeof(double), m, f);
    }
    fclose(f);
    printf("%g\n", x[0]);
    return 0;
}
"""


def hammer(mcap: Path | None, nothing: bool = False) -> tuple[float, int, int]:
    """(wall time [s], points, doubles per point recorded) of one shipped-hammer run."""
    cfg = read_run(models.SHIPPED / "hammer.toml")
    if nothing:
        cfg.log_variables = {}
    ext = amb_extensions(native=True)
    sim = load(cfg, extensions=ext)
    observers = [McapRecorder(mcap), *ext.observers()] if mcap else []
    try:
        t0 = time.perf_counter()
        res = sim.run(observers)
        wall = time.perf_counter() - t0
        doubles = sum(1 + len(ch.names) for ch in sim.log_channels) if mcap else 0
    finally:
        sim.system.close()
    assert res.status == "ok" and sim.loop == "compiled", (res.message, sim.loop)
    return wall, res.steps + 1, doubles


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant, interleaved; the best is printed")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    ensure(models.machine(models.SHIPPED), ["AmbRotor", "AmbActuator", "AmbController"], native=True)
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        exe = tmp / "c_loop"
        (tmp / "c_loop.c").write_text(C_LOOP)
        subprocess.run(["cc", "-O2", "-o", str(exe), str(tmp / "c_loop.c")], check=True)
        _, points, doubles = hammer(tmp / "probe.mcap")
        with open(tmp / "probe.mcap", "rb") as f:
            stats = make_reader(f, validate_crcs=True).get_summary().statistics
        assert all(stats.channel_message_counts[c] == points for c in (1, 2, 3)), stats
        for i in range(a.repeat):  # a new file each run, as every run of amb-cosim writes one
            for key, mcap, nothing in (
                ("unlogged", None, False),
                ("logged", tmp / f"run{i}.mcap", False),
                ("nothing logged", tmp / f"none{i}.mcap", True),
            ):
                best[key] = min(best.get(key, float("inf")), hammer(mcap, nothing)[0])
            t0 = time.perf_counter()
            subprocess.run(
                [str(exe), str(points), str(doubles), str(tmp / f"c{i}.bin")], check=True, capture_output=True
            )
            best["C loop"] = min(best.get("C loop", float("inf")), time.perf_counter() - t0)
    us = {k: v / points * 1e6 for k, v in best.items()}
    print(f"the shipped hammer: {points} points, {doubles} doubles per point recorded; best of {a.repeat}")
    for k in ("unlogged", "logged", "nothing logged", "C loop"):
        print(f"  {k:<16}{us[k]:>8.2f} us/point")
    print(f"logged / unlogged          {us['logged'] / us['unlogged']:6.2f}")
    print(f"logged / C loop            {us['logged'] / us['C loop']:6.2f}")
    print(f"nothing logged / unlogged  {us['nothing logged'] / us['unlogged']:6.2f}")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
