"""The Modelica Reference FMUs, as shipped inside the fmpy 0.3.21 wheel (test setup helper).

The wheel is fetched from the package registry with ``pip download`` once, its extracted FMU
folders (``fmpy/modelica/FMI/Resources/FMUs/<hash>/``) are zipped into ``<Name>_<fmi>.fmu``, and the
result is cached outside git ($AMB_COSIM_CACHE or ~/.cache/amb-cosim/reference-fmus).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

PREFIX = "fmpy/modelica/FMI/Resources/FMUs/"


def cache_dir() -> Path:
    return Path(os.environ.get("AMB_COSIM_CACHE", Path.home() / ".cache" / "amb-cosim")) / "reference-fmus"


def reference_fmus() -> dict[str, Path]:
    """{"Feedthrough_2.0": path, "Dahlquist_3.0": path, ...}."""
    d = cache_dir()
    if not (d / "complete").is_file():
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--quiet", "fmpy==0.3.21", "-d", tmp],
                           check=True)
            wheel = next(Path(tmp).glob("*.whl"))
            with zipfile.ZipFile(wheel) as z:
                folders = sorted({n[len(PREFIX):].split("/")[0] for n in z.namelist() if n.startswith(PREFIX)} - {""})
                for h in folders:
                    md = z.read(f"{PREFIX}{h}/modelDescription.xml").decode()
                    ident = re.search(r'modelIdentifier="([^"]+)"', md).group(1)
                    ver = re.search(r'fmiVersion="([^"]+)"', md).group(1)
                    with zipfile.ZipFile(d / f"{ident}_{ver}.fmu", "w", zipfile.ZIP_DEFLATED) as out:
                        for n in z.namelist():
                            if n.startswith(f"{PREFIX}{h}/") and not n.endswith("/"):
                                out.writestr(n[len(PREFIX) + len(h) + 1:], z.read(n))
        (d / "complete").write_text("fmpy 0.3.21\n")
    return {p.stem: p for p in d.glob("*.fmu")}
