"""Sustained load: 60 s simulated at 10 kHz with every output logged, memory measured as it runs.

The shipped Lantto hammer system (nonlinear actuator, Eq 34 controller sampled at the 100 us macro
step, levitated start) with the 2.5 N s hammer at 0.01 s and a 100 N, 37 Hz sine on the 1-end in y
for the whole run (so the signals never go flat and the chunks compress as real data does), run
through ``run_file`` as ``amb-cosim run`` does: MCAP recorder, statistics, the AMB layer's
observers. Prints the resident set size (current and peak, from /proc/self/status) at 1 s, 10 s
and 60 s of simulated time, the wall time per step, the file size against the estimate the run
is checked with (recording_size.py), and the message count of the file against
samples x channels (plus the events). Usage:

    python benchmarks/sustained_load.py [--stop 60] [--quick]

Exits non-zero only if the file's message count differs from samples x channels (a lost or
duplicated message); the speed and memory figures are printed, never asserted.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import tomli_w
from mcap.reader import make_reader

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.recording_size import BYTES_PER_VALUE
from amb_cosim.orchestrator.engine.observe.observer import Observer, RunInfo
from amb_cosim.orchestrator.engine.run import run_file

STEP = 1e-4  # [s] 10 kHz
MARKS = (1.0, 10.0, 60.0)  # [s] simulated times at which memory is read


def rss_mb() -> tuple[float, float]:
    """(current, peak) resident set size of this process [MB]."""
    vals = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, rest = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            vals[key] = int(rest.split()[0]) / 1024
    return vals["VmRSS"], vals["VmHWM"]


class MemoryProbe(Observer):
    """Reads the RSS when the run passes each of ``marks`` [s] and prints progress to stderr."""

    def __init__(self, marks):
        self.marks = sorted(marks)
        self.seen: dict[float, tuple[float, float, float]] = {}  # mark -> (rss, peak, wall)

    def start(self, run: RunInfo) -> None:
        self._wall0 = time.perf_counter()
        self._i = 0

    def sample(self, t: float, k: int) -> None:
        if self._i < len(self.marks) and t >= self.marks[self._i] - 1e-9:
            wall = time.perf_counter() - self._wall0
            self.seen[self.marks[self._i]] = (*rss_mb(), wall)
            print(f"  t = {t:5.1f} s simulated after {wall:6.1f} s wall", file=sys.stderr, flush=True)
            self._i += 1


def run_toml(folder: Path, stop: float) -> Path:
    doc = tomllib.loads((models.SHIPPED / "hammer.toml").read_text())
    doc["system"] = (models.SHIPPED / "system.ssd").as_posix()
    doc.update(stop_time=stop, step=STEP, log={"every": 1}, output={"file": "sustained.mcap", "max_gigabytes": 50.0})
    doc["parameters"].setdefault("controller", {})["Ts"] = STEP
    doc["events"].append({"kind": "sine", "target": "rotor.Fd_1y", "time": 0.0, "amplitude": 100.0, "frequency": 37.0})
    p = folder / "sustained.toml"
    p.write_text(tomli_w.dumps(doc))
    return p


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stop", type=float, default=60.0, help="simulated time [s] (default 60)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.stop = 10.0
    marks = [m for m in MARKS if m < a.stop] + [a.stop]
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        probe = MemoryProbe(marks)
        rss0 = rss_mb()
        print(f"sustained load: {a.stop:g} s simulated at {1 / STEP:.0f} Hz, every output logged", file=sys.stderr)
        t0 = time.perf_counter()
        summary, out = run_file(
            run_toml(d, a.stop),
            d / "sustained.mcap",
            observers=[probe],
            extensions=amb_extensions(2, quiet=True),
            warn=None,
        )
        wall = time.perf_counter() - t0
        size = out.stat().st_size
        with open(out, "rb") as f:
            s = make_reader(f).get_summary()
        counts = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
        data = {t: n for t, n in counts.items() if t != "/events"}
        fields = {s.channels[c].topic: json.loads(s.channels[c].metadata.get("fields", "[]")) for c in s.channels}
    steps = summary["steps"]
    samples = steps + 1
    per_sample = sum(len(fields[t]) for t in data)
    est = samples * per_sample * BYTES_PER_VALUE["cdr"]
    print(
        f"status {summary['status']}, {steps} steps in {wall:.1f} s wall: {wall / steps * 1e6:.1f} us/step, "
        f"real-time factor {a.stop / wall:.3f}"
    )
    print(f"{'simulated':>10} {'wall [s]':>9} {'RSS [MB]':>9} {'peak RSS [MB]':>14}")
    print(f"{'before':>10} {'':>9} {rss0[0]:>9.0f} {rss0[1]:>14.0f}")
    for m in marks:
        rss, peak, w = probe.seen[m]
        print(f"{m:>8.0f} s {w:>9.1f} {rss:>9.0f} {peak:>14.0f}")
    r10, r_end = probe.seen[marks[-2] if len(marks) > 1 else marks[0]][1], probe.seen[marks[-1]][1]
    print(
        f"peak RSS growth from {marks[-2] if len(marks) > 1 else marks[0]:g} s to {marks[-1]:g} s: {r_end - r10:+.1f} MB"
    )
    print(
        f"file {size / 1e6:.1f} MB, estimated {est / 1e6:.1f} MB before the run (ratio {size / est:.2f}), "
        f"{size / (samples * per_sample):.2f} bytes per logged value"
    )
    expected = samples * len(data)
    got = sum(data.values())
    ok = got == expected and all(n == samples for n in data.values())
    print(
        f"messages: {got} on {len(data)} channels = {samples} samples x {len(data)} channels "
        f"{'(equal)' if ok else f'MISMATCH: expected {expected}'}; plus {counts.get('/events', 0)} events"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
