"""Memory of ``amb-cosim recover`` against the size of the file: it streams one chunk at a time.

Writes an MCAP of ``--megabytes`` of 1 KiB messages of random bytes (incompressible, so the file
is as large as its content; 1 MiB chunks), cuts it inside its last chunk (as a kill leaves it),
runs ``amb-cosim recover`` on it in a child process and prints the child's peak resident memory
and wall time. Printed, never asserted. Usage:

    python benchmarks/recover_memory.py [--megabytes 1024] [--quick]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.writer import Writer

from amb_cosim.orchestrator.cli.main import exit_after


def write_cut_recording(path: Path, megabytes: int) -> int:
    """The cut file's size [B]."""
    block = np.random.default_rng(0).integers(0, 256, 4 << 20, dtype=np.uint8).tobytes()
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1 << 20)
        w.start()
        cid = w.register_channel("/data", "raw", w.register_schema("raw", "", b""))
        for i in range(megabytes * 1024):
            j = (i % 4096) * 1024
            w.add_message(cid, i * 1000, block[j : j + 1024], i * 1000)
        w.finish()
    size = path.stat().st_size - 300_000
    with open(path, "r+b") as f:
        f.truncate(size)
    return size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--megabytes", type=int, default=1024, help="size of the recording [MiB]")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    args = ap.parse_args()
    if args.quick:
        args.megabytes = 64
    exe = Path(sys.executable).with_name("amb-cosim")
    with tempfile.TemporaryDirectory() as d:
        broken, fixed = Path(d) / "big.mcap", Path(d) / "fixed.mcap"
        size = write_cut_recording(broken, args.megabytes)
        t0 = time.perf_counter()
        r = subprocess.run([str(exe), "recover", str(broken), "-o", str(fixed)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            sys.exit(f"recover failed: {r.stderr.strip()}")
        rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # [MiB] (Linux: KiB)
        print(f"recover of a {size / 2**20:,.0f} MiB recording: peak RSS {rss:.0f} MiB, {wall:.1f} s")
        print(f"  {r.stdout.strip().splitlines()[0]}")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
