"""Digests of the shipped runs' recordings, to compare two versions of the tool bit for bit.

    python tests/e2e/recording_digests.py digests.json [--quick]

Runs the hammer, Fig 33 (medium), Fig 35 (one end) and an excerpt of the compensated run-up in
every stepping configuration (pythonfmu FMI 2.0 in the Python loop and in the compiled loop,
pythonfmu FMI 3.0, native FMUs in the compiled loop) and writes, per run and configuration, a
SHA-256 of every channel's messages (log time, publish time and payload, in file order). Wall-clock
metadata and attachments are left out: they name the machine and the time. Run it with two
installs and compare the files (``cmp``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
from pathlib import Path

from mcap.reader import make_reader

from amb_cosim.models import SHIPPED

try:  # the layout with rooms inside the engine and the AMB layer
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.config.runfile import read_run
except ImportError:  # the flat layout before it
    from amb_cosim.orchestrator.amb.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.runfile import read_run
from amb_cosim.orchestrator.engine.run import run_config

#: run file -> stop time [s] (None: the run file's own)
RUNS = {"hammer.toml": None, "fig33_medium.toml": 0.1, "fig35_1end.toml": 0.1, "runup_comp.toml": 0.05}
#: name -> (FMI version of our FMUs, native builds, the compiled loop)
SETUPS = {
    "fmi2-python": (2, False, False),
    "fmi2-compiled": (2, False, True),
    "fmi3": (3, False, True),
    "native-compiled": (2, True, True),
}


def digest(mcap: Path) -> dict[str, str]:
    """{topic: sha256 of its messages' (log time, publish time, data) in file order}."""
    hashes: dict[str, hashlib._Hash] = {}
    with open(mcap, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            h = hashes.setdefault(channel.topic, hashlib.sha256())
            h.update(message.log_time.to_bytes(8, "little") + message.publish_time.to_bytes(8, "little"))
            h.update(message.data)
    return {t: h.hexdigest() for t, h in sorted(hashes.items())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", help="JSON file of the digests")
    ap.add_argument("--quick", action="store_true", help="the hammer only")
    a = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for run, stop in RUNS.items():
            if a.quick and run != "hammer.toml":
                continue
            for name, (fmi, native, compiled) in SETUPS.items():
                cfg = read_run(SHIPPED / run)
                if stop is not None:
                    cfg.stop_time = stop
                mcap = Path(tmp) / f"{run}-{name}.mcap"
                summary, _ = run_config(
                    cfg, mcap, extensions=amb_extensions(fmi, native=native), warn=None, fast_path=compiled
                )
                out[f"{run} {name}"] = {
                    "status": summary["status"],
                    "steps": summary["steps"],
                    "loop": summary["loop"].split(" (")[0],
                    "topics": digest(mcap),
                }
                print(f"{run:<20} {name:<16} {summary['status']:<8} {summary['loop']}", flush=True)
    Path(a.output).write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
