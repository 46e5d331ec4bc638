"""What a stop costs: the latency of SIGINT in the compiled loop, and what a SIGKILL loses.

1. *Stop latency*: the shipped Lantto hammer system stepped in the compiled loop for a long run
   (everything logged to MCAP), SIGINT sent to the process from a timer thread at a random
   moment; the figure is the wall time from the signal to the run's end (the recording
   finished). The loop returns to Python within ``fastpath.BUDGET`` of wall time, where the stop
   is seen.
2. *Loss on SIGKILL*: ``amb-cosim run`` of the hammer paced at ``--factor`` x real time, killed at
   random moments from 0.05 s to a few seconds after it started (so also while it loads), then
   ``amb-cosim recover``: what was recovered, and the wall time from the file's last write (its
   modification time) to the kill, the wall time of data lost at most (at ``--factor`` x real
   time, that times the factor in simulated time).

Printed, never asserted (a shared machine shows its other tenants here). Usage:

    python benchmarks/stop_and_kill.py [--stops 10] [--kills 20] [--factor 0.05] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

import tomli_w

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.observe.observer import Observer
from amb_cosim.orchestrator.engine.readback.readback import read_signals
from amb_cosim.orchestrator.engine.run import run_file
from amb_cosim.orchestrator.engine.step.signals import deferred_signals


class _Ends(Observer):
    """Notes when the first point after point 0 arrives and when the run ends."""

    def __init__(self) -> None:
        self.stepping = threading.Event()
        self.ended = 0.0

    def sample(self, t: float, k: int) -> None:
        if k:
            self.stepping.set()

    def sample_rows(self, ts, ks, rows, column) -> None:
        self.stepping.set()

    def finish(self, result) -> None:
        self.ended = time.perf_counter()


def long_hammer(folder: Path, stop_time: float, realtime: float | None = None) -> Path:
    doc = tomllib.loads((models.SHIPPED / "hammer.toml").read_text())
    doc["system"] = (models.SHIPPED / "system.ssd").as_posix()
    doc["stop_time"] = stop_time
    if realtime:
        doc["realtime"] = realtime
    p = folder / "long.toml"
    p.write_text(tomli_w.dumps(doc))
    return p


def stop_latency(folder: Path, rng: random.Random) -> tuple[float, str]:
    """[s] from a SIGINT to the end of a compiled-loop run, and the loop that ran."""
    ends, sent = _Ends(), [0.0]

    def interrupt() -> None:
        ends.stepping.wait(60)
        time.sleep(rng.uniform(0.05, 0.5))
        sent[0] = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)

    stop: list[str] = []
    with deferred_signals(stop):
        threading.Thread(target=interrupt, daemon=True).start()
        summary, _ = run_file(
            long_hammer(folder, 20.0), folder / "stop.mcap", [ends], extensions=amb_extensions(), warn=None, stop=stop
        )
    return ends.ended - sent[0], summary["loop"]


def kill_and_recover(folder: Path, i: int, delay: float, factor: float) -> tuple[str, float]:
    """(outcome, wall time [s] from the last chunk written to the kill) of one SIGKILL at ``delay``."""
    out, fixed = folder / f"k{i}.mcap", folder / f"k{i}.fixed.mcap"
    exe = Path(sys.executable).with_name("amb-cosim")
    run = long_hammer(folder, 20.0, factor)
    p = subprocess.Popen([str(exe), "run", str(run), "-o", str(out), "-q"], stdout=subprocess.DEVNULL)
    time.sleep(delay)
    p.kill()
    killed = time.time()
    p.wait()
    if not out.is_file():
        return "no file (killed while loading)", math.nan
    wall = killed - os.stat(out).st_mtime
    r = subprocess.run([str(exe), "recover", str(out), "-o", str(fixed)], capture_output=True, text=True)
    if r.returncode != 0:
        return f"recover exit {r.returncode}: {r.stderr.strip()}", wall
    rotor = read_signals(fixed).get("/rotor")
    if rotor is None or not rotor["t"].size:
        return "recovered: header, metadata and attachments", wall
    return f"recovered: {rotor['t'].size} points to t = {rotor['t'][-1]:.4f} s", wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stops", type=int, default=10)
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--factor", type=float, default=0.05, help="pacing of the killed runs (x real time)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    args = ap.parse_args()
    if args.quick:
        args.stops = 3
        args.kills = 3
    rng = random.Random(1)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        lat = [stop_latency(folder, rng) for _ in range(args.stops)]
        ms = sorted(1e3 * x for x, _ in lat)
        print(
            f"stop latency, {lat[0][1]} loop, {len(ms)} SIGINTs: median {ms[len(ms) // 2]:.1f} ms, worst {ms[-1]:.1f} ms"
        )
        for i, delay in enumerate(sorted(rng.uniform(0.05, 4.0) for _ in range(args.kills))):
            outcome, wall = kill_and_recover(folder, i, delay, args.factor)
            last = f"; last write {wall:.2f} s before the kill" if math.isfinite(wall) else ""
            print(f"SIGKILL {delay:5.2f} s after the start: {outcome}{last}")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
