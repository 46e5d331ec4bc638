"""Recording and reading back: the binary (CDR) encoding against JSON, measured side by side.

The shipped hammer system (models/lantto/hammer.toml, 10 us steps, every output of the three
FMUs logged) is run for ``--stop`` seconds once per encoding; for each the wall time of the run,
the file size and the time ``read_signals`` takes to decode the whole file into numpy arrays
are printed, with the ratios, and the two decodes are checked identical. Usage:

    python benchmarks/recording_speed.py [--stop 0.3] [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.readback.readback import read_signals
from amb_cosim.orchestrator.engine.run import run_file


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stop", type=float, default=0.3, help="simulated time [s] (default 0.3)")
    ap.add_argument(
        "--repeat", type=int, default=3, help="runs and read-backs per encoding, interleaved; the best is printed"
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
        a.stop = 0.1
    hammer = (models.SHIPPED / "hammer.toml").read_text()
    res, decoded = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for enc in ["cdr", "json"] * a.repeat:
            run = tmp / f"{enc}.toml"
            text = hammer.replace('system = "system.ssd"', f'system = "{(models.SHIPPED / "system.ssd").as_posix()}"')
            text = text.replace("stop_time = 0.3 ", f"stop_time = {a.stop} ").replace(
                "[log]\nevery = 1", f'[log]\nevery = 1\nencoding = "{enc}"'
            )
            run.write_text(text)
            t0 = time.perf_counter()
            summary, out = run_file(run, tmp / f"{enc}.mcap", extensions=amb_extensions(), warn=None)
            wall = time.perf_counter() - t0
            t0 = time.perf_counter()
            decoded[enc] = read_signals(out)
            read = time.perf_counter() - t0
            msgs = sum(next(iter(s.values())).size for s in decoded[enc].values())
            best = res.get(enc, {"run": wall, "read": read})
            res[enc] = {
                "run": min(wall, best["run"]),
                "steps": summary["steps"],
                "size": out.stat().st_size,
                "read": min(read, best["read"]),
                "messages": msgs,
            }
    for topic, sig in decoded["cdr"].items():
        for k, v in sig.items():
            assert np.array_equal(v, decoded["json"][topic][k]), (topic, k)
    print(f"hammer, {a.stop:g} s at 10 us, every output logged ({res['cdr']['messages']:,} messages per file)")
    print(f"{'encoding':<9} {'run [s]':>8} {'us/step':>8} {'file [MB]':>10} {'read back [s]':>14} {'us/message':>11}")
    for enc, r in res.items():
        print(
            f"{enc:<9} {r['run']:>8.2f} {r['run'] / r['steps'] * 1e6:>8.1f} {r['size'] / 1e6:>10.2f} {r['read']:>14.3f} "
            f"{r['read'] / r['messages'] * 1e6:>11.2f}"
        )
    c, j = res["cdr"], res["json"]
    print(
        f"ratios json / cdr: run {j['run'] / c['run']:.2f}, file {j['size'] / c['size']:.2f}, read back {j['read'] / c['read']:.2f}"
    )
    print("decoded arrays identical in both encodings")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
