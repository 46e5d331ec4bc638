"""Stepping speed of this install against another one (e.g. the previous release), interleaved.

The shipped hammer (models/lantto/hammer.toml: nonlinear actuator, Eq 34 controller, levitated
start, 0.3 s at 10 us) in two configurations:

* native FMUs in the compiled loop (the fastest path), unlogged and with every output logged;
* pythonfmu FMUs (FMI 2.0) in the Python loop, unlogged;

and the start of the run-up without compensation (models/lantto/runup_nocomp.toml, 0.2 s at
50 us) with native FMUs: its speed ramp changes the rotor's input at every point, so the points
run in the Python loop even where the compiled loop is on.

Each measurement is a fresh process of one interpreter that loads the run and times
``Simulation.run`` alone (CPU time per communication point); the two interpreters take turns,
``--repeat`` times, so a drift of the machine's speed hits both. Prints the best and the median
of each and the ratio this / other of the medians. Usage:

    python benchmarks/versions_speed.py --other /path/to/other/venv/bin/python [--repeat 5] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from amb_cosim.orchestrator.cli.main import exit_after

#: name -> (run file, native FMUs, the compiled loop, log every output, stop time [s])
CASES = {
    "native, compiled, unlogged": ("hammer.toml", True, True, False, 0.3),
    "native, compiled, logged": ("hammer.toml", True, True, True, 0.3),
    "pythonfmu, Python loop, unlogged": ("hammer.toml", False, False, False, 0.05),
    "native, a running ramp, logged": ("runup_nocomp.toml", True, True, True, 0.2),
}


def measure(case: str) -> float:
    """CPU microseconds per communication point of one run of ``case`` in this process."""
    from amb_cosim.models import SHIPPED

    try:  # the layout with rooms inside the engine and the AMB layer
        from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
        from amb_cosim.orchestrator.engine.config.runfile import read_run
        from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
    except ImportError:  # the flat layout before it
        from amb_cosim.orchestrator.amb.extensions import amb_extensions
        from amb_cosim.orchestrator.engine.mcap_log import McapRecorder
        from amb_cosim.orchestrator.engine.runfile import read_run
    from amb_cosim.orchestrator.engine.run import load

    run, native, compiled, logged, stop = CASES[case]
    cfg = read_run(SHIPPED / run)
    cfg.stop_time = stop
    if not logged:
        cfg.log_variables = {}
    sim = load(cfg, extensions=amb_extensions(native=native))
    sim.fast_path = compiled
    with tempfile.TemporaryDirectory() as tmp:
        observers = [McapRecorder(Path(tmp) / "run.mcap", encoding=cfg.log_encoding)] if logged else []
        try:
            t0 = time.process_time()
            result = sim.run(observers)
            cpu = time.process_time() - t0
        finally:
            sim.system.close()
    if result.status != "ok":
        raise SystemExit(f"{case}: {result.status} {result.message}")
    return cpu / result.steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, help="the other install's Python interpreter")
    ap.add_argument("--repeat", type=int, default=5, help="measurements of each case and install")
    ap.add_argument("--worker", help=argparse.SUPPRESS)  # internal: measure one case
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    if a.worker:
        print(json.dumps(measure(a.worker)))
        return
    pythons = {"this": sys.executable, "other": a.other}
    caches = {k: tempfile.mkdtemp(prefix=f"fmus-{k}-") for k in pythons}
    here = Path(__file__).resolve()
    times: dict[tuple[str, str], list[float]] = {}
    for case in CASES:
        for rep in range(a.repeat + 1):  # the first round builds the FMUs and warms the caches
            for who, exe in pythons.items():
                env = {**os.environ, "AMB_COSIM_FMU_DIR": caches[who]}
                r = subprocess.run(
                    [exe, str(here), "--other", exe, "--worker", case],
                    capture_output=True,
                    text=True,
                    env=env,
                    cwd=tempfile.gettempdir(),
                    check=False,
                )
                if r.returncode != 0:
                    raise SystemExit(f"{who} ({exe}), {case}: {r.stderr.strip()[-400:]}")
                if rep:
                    times.setdefault((case, who), []).append(json.loads(r.stdout.strip().splitlines()[-1]))
    print(f"{'case':<34} {'this us/point':>14} {'other us/point':>15} {'this/other':>11}  (best, median of {a.repeat})")
    for case in CASES:
        this, other = times[case, "this"], times[case, "other"]
        ratio = statistics.median(this) / statistics.median(other)
        print(
            f"{case:<34} {min(this):6.2f} {statistics.median(this):6.2f}  "
            f"{min(other):6.2f} {statistics.median(other):6.2f}   {ratio:9.3f}"
        )


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
