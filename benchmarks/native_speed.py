"""Native FMUs and the compiled stepping loop against pythonfmu FMUs and the Python loop, side by side.

The hammer scenario of models/lantto/hammer.toml (nonlinear actuator, Eq 34 controller, levitated
start, 2.5 N s hammer at the 1-end), all in one process, interleaved, the best of ``--repeat``:

1. 0.5 s at a 100 us macro step (controller sampled at 100 us), every output logged to MCAP (CDR)
   and without logging: pythonfmu FMUs in the Python loop (the baseline), native FMUs in the
   Python loop, native FMUs in the compiled loop;
2. the shipped hammer (0.3 s at 10 us) with native FMUs in the compiled loop: every point logged,
   every 10th logged, nothing logged -- real-time factors;
3. where the time of the fastest logged run goes: the compiled loop alone (no observers) against
   the same run logged (``benchmarks/recording_cost.py`` takes the recording apart further).

Unlogged runs have no observer at all; every logged variant's peak displacement is checked
against the baseline's. Usage:

    python benchmarks/native_speed.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
from amb_cosim.orchestrator.engine.observe.observer import Observer
from amb_cosim.orchestrator.engine.run import load

VARIANTS = {
    "pythonfmu, Python loop": (False, False),
    "native, Python loop": (True, False),
    "native, compiled loop": (True, True),
}


def run(
    native: bool, fast: bool, mcap: Path | None, stop: float | None = None, step: float | None = None, every: int = 1
) -> tuple[float, float, int]:
    """(wall time [s], peak |y_1x| [m] of the logged points, steps) of one hammer run; without
    ``mcap`` no observer at all (and no peak: nan)."""
    cfg = read_run(models.SHIPPED / "hammer.toml")
    if stop is not None:
        cfg.stop_time = stop
    if step is not None:
        cfg.step = step
        cfg.parameters.setdefault("controller", {})["Ts"] = step
    cfg.log_every = every
    sim = load(cfg, extensions=amb_extensions(native=native))
    sim.fast_path = fast
    peak = PeakY()
    try:
        t0 = time.perf_counter()
        res = sim.run([McapRecorder(mcap), peak] if mcap else [])
        wall = time.perf_counter() - t0
    finally:
        sim.system.close()
    assert res.status == "ok", res.message
    assert (sim.loop == "compiled") == fast, sim.loop
    return wall, peak.value, res.steps


class PeakY(Observer):
    """Peak |rotor.y_1x| of the logged points (an observer reading the channel buffer)."""

    def start(self, info):
        ch = next(c for c in info.channels if c.instance == "rotor")
        self.buf, self.i, self.value = ch.buffer, ch.index[ch.names.index("y_1x")], 0.0

    value = float("nan")

    def sample(self, t, k):
        self.value = max(self.value, abs(self.buf[self.i]))

    def sample_rows(self, ts, ks, rows, column):
        self.value = max(self.value, float(np.max(np.abs(rows[:, column(self.buf) + self.i]))))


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
    m = models.machine(models.SHIPPED)
    ensure(m)
    ensure(m, ["AmbRotor", "AmbActuator", "AmbController"], native=True)  # built outside the timing
    best: dict[tuple, tuple[float, float, int]] = {}

    def keep(key, r):
        if key not in best or r[0] < best[key][0]:
            best[key] = r

    with tempfile.TemporaryDirectory() as tmp:
        mcap = Path(tmp) / "run.mcap"
        for _ in range(a.repeat):
            for name, (native, fast) in VARIANTS.items():
                for logged in (True, False):
                    keep((1, name, logged), run(native, fast, mcap if logged else None, stop=0.5, step=1e-4))
            for every in (1, 10, 0):
                keep((2, every), run(True, True, mcap if every else None, every=every or 1))
    base_peak = best[(1, "pythonfmu, Python loop", True)][1]
    print("1. hammer 0.5 s at 100 us (5000 steps), nonlinear actuator, best of", a.repeat)
    print(
        f"{'FMUs, loop':<26}{'logged us/step':>16}{'ratio':>8}{'unlogged us/step':>18}{'ratio':>8}{'peak y_1x [um]':>16}"
    )
    ref = {lg: best[(1, "pythonfmu, Python loop", lg)][0] for lg in (True, False)}
    for name in VARIANTS:
        (wl, pk, n), (wu, _, _) = best[(1, name, True)], best[(1, name, False)]
        print(
            f"{name:<26}{wl / n * 1e6:>16.1f}{ref[True] / wl:>8.1f}{wu / n * 1e6:>18.1f}{ref[False] / wu:>8.1f}{pk * 1e6:>16.3f}"
        )
        assert abs(pk - base_peak) <= 1e-9 * base_peak, (name, pk, base_peak)
    print("\n2. the shipped hammer, 0.3 s at 10 us (30000 steps), native FMUs, compiled loop")
    for every, label in ((1, "every point logged"), (10, "every 10th point logged"), (0, "nothing logged")):
        w, _, n = best[(2, every)]
        print(f"  {label:<26}{w:>8.3f} s  {w / n * 1e6:>6.2f} us/step  real-time factor {0.3 / w:6.2f}")
    w_log, _, n = best[(1, "native, compiled loop", True)]
    w_free = best[(1, "native, compiled loop", False)][0]
    print("\n3. where the time of the logged native run goes (100 us steps, 3 channels = 3 messages per point)")
    print(f"  stepping the FMUs in the compiled loop      {w_free / n * 1e6:6.2f} us/step")
    print(f"  recording (the observers at each point)     {(w_log - w_free) / n * 1e6:6.2f} us/step")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
