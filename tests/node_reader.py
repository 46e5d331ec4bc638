"""Independent TypeScript readers run by Node (test setup helper): the MCAP reader (@mcap/core, with
@foxglove/cdr and fzstd) and Foxglove's WebSocket protocol client with the viewer's ros2msg
decoders. Each package set is installed from the npm registry once into a cache outside git
($AMB_COSIM_CACHE or ~/.cache/amb-cosim/node-*), then a script of ``node/`` runs in it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

from amb_cosim.orchestrator.engine.load.cache import exclusive

PACKAGES = ["@mcap/core@2.2.2", "@foxglove/cdr@3.5.0", "fzstd@0.1.1"]
LIVE_PACKAGES = [
    "@foxglove/ws-protocol@0.8.0",
    "@foxglove/rosmsg@5.0.5",
    "@foxglove/rosmsg2-serialization@3.1.0",
    "ws@8.23.4",
]
DECODE_PACKAGES = ["@mcap/core@2.2.2", "fzstd@0.1.1", "@foxglove/rosmsg@5.0.5", "@foxglove/rosmsg2-serialization@3.1.0"]
SCRIPT = Path(__file__).resolve().parent / "node" / "read_mcap.mjs"
DECODE_SCRIPT = Path(__file__).resolve().parent / "node" / "decode_mcap.mjs"
LIVE_SCRIPT = Path(__file__).resolve().parent / "node" / "live_client.mjs"


def cache_dir(name: str = "mcap") -> Path:
    return Path(os.environ.get("AMB_COSIM_CACHE", Path.home() / ".cache" / "amb-cosim")) / f"node-{name}"


def node_modules(packages: list[str] = PACKAGES, name: str = "mcap") -> Path:
    """The folder where ``packages`` are installed (installed first if they are not; one
    process installs while the others, e.g. parallel test workers, wait)."""
    d = cache_dir(name)
    stamp = d / "complete"

    def current() -> bool:
        return stamp.is_file() and stamp.read_text() == " ".join(packages)

    if not current():
        if shutil.which("node") is None or shutil.which("npm") is None:
            raise RuntimeError("the independent MCAP reader needs Node.js and npm on PATH")
        d.mkdir(parents=True, exist_ok=True)
        with exclusive(d):
            if not current():
                (d / "package.json").write_text('{"name": "amb-cosim-mcap-check", "private": true}\n')
                subprocess.run(
                    ["npm", "install", "--no-audit", "--no-fund", "--silent", *packages], cwd=d, check=True, timeout=600
                )
                stamp.write_text(" ".join(packages))
    return d


def read_with_node(mcap: Path) -> dict:
    """{topic: {schema, schemaEncoding, encoding, metadata, count, values}} as @mcap/core reads it."""
    d = node_modules()
    r = subprocess.run(
        ["node", str(SCRIPT), str(mcap)], cwd=d, capture_output=True, text=True, timeout=300, check=False
    )
    if r.returncode != 0:
        raise AssertionError(f"@mcap/core could not read {mcap}: {r.stderr}")
    return json.loads(r.stdout)


def live_client(url: str, topic: str) -> subprocess.Popen:
    """Start Foxglove's protocol client (``node/live_client.mjs``) on ``url``, subscribing to
    ``topic``; its stdout is the JSON it prints when the server closes the connection."""
    d = node_modules(LIVE_PACKAGES, "live")
    return subprocess.Popen(
        ["node", str(LIVE_SCRIPT), url, topic], cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def decode_with_foxglove(mcap: Path) -> dict:
    """{topic: {fields, rows}} of every ros2msg/cdr channel as the Foxglove viewer decodes it
    (``node/decode_mcap.mjs``; 64-bit integers as decimal strings)."""
    d = node_modules(DECODE_PACKAGES, "decode")
    r = subprocess.run(
        ["node", str(DECODE_SCRIPT), str(mcap)], cwd=d, capture_output=True, text=True, timeout=300, check=False
    )
    if r.returncode != 0:
        raise AssertionError(f"Foxglove's decoders could not read {mcap}: {r.stderr}")
    return json.loads(r.stdout)
