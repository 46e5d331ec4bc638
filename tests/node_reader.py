"""The independent TypeScript MCAP reader (@mcap/core, with @foxglove/cdr and fzstd) run by Node
(test setup helper): the npm packages are installed from the registry once into a cache outside
git ($AMB_COSIM_CACHE or ~/.cache/amb-cosim/node-mcap), then ``node/read_mcap.mjs`` reads a file."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

PACKAGES = ["@mcap/core@2.2.2", "@foxglove/cdr@3.5.0", "fzstd@0.1.1"]
SCRIPT = Path(__file__).resolve().parent / "node" / "read_mcap.mjs"


def cache_dir() -> Path:
    return Path(os.environ.get("AMB_COSIM_CACHE", Path.home() / ".cache" / "amb-cosim")) / "node-mcap"


def node_modules() -> Path:
    d = cache_dir()
    stamp = d / "complete"
    if not stamp.is_file() or stamp.read_text() != " ".join(PACKAGES):
        if shutil.which("node") is None or shutil.which("npm") is None:
            raise RuntimeError("the independent MCAP reader needs Node.js and npm on PATH")
        d.mkdir(parents=True, exist_ok=True)
        (d / "package.json").write_text('{"name": "amb-cosim-mcap-check", "private": true}\n')
        subprocess.run(
            ["npm", "install", "--no-audit", "--no-fund", "--silent", *PACKAGES], cwd=d, check=True, timeout=600
        )
        stamp.write_text(" ".join(PACKAGES))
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
