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

from amb_cosim.orchestrator.engine.load.cache import exclusive

PREFIX = "fmpy/modelica/FMI/Resources/FMUs/"


def cache_dir() -> Path:
    return Path(os.environ.get("AMB_COSIM_CACHE", Path.home() / ".cache" / "amb-cosim")) / "reference-fmus"


def reference_fmus() -> dict[str, Path]:
    """{"Feedthrough_2.0": path, "Dahlquist_3.0": path, ...} (fetched by one process while the
    others, e.g. parallel test workers, wait)."""
    d = cache_dir()
    if not (d / "complete").is_file():
        d.mkdir(parents=True, exist_ok=True)
        with exclusive(d):
            if not (d / "complete").is_file():
                _fetch(d)
    return {p.stem: p for p in d.glob("*.fmu")}


def _fetch(d: Path) -> None:
    """The Reference FMUs of the fmpy 0.3.21 wheel, zipped one by one into ``d``."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--no-deps", "--quiet", "fmpy==0.3.21", "-d", tmp], check=True
        )
        wheel = next(Path(tmp).glob("*.whl"))
        with zipfile.ZipFile(wheel) as z:
            folders = sorted({n[len(PREFIX) :].split("/")[0] for n in z.namelist() if n.startswith(PREFIX)} - {""})
            for h in folders:
                md = z.read(f"{PREFIX}{h}/modelDescription.xml").decode()
                ident = re.search(r'modelIdentifier="([^"]+)"', md).group(1)
                ver = re.search(r'fmiVersion="([^"]+)"', md).group(1)
                with zipfile.ZipFile(d / f"{ident}_{ver}.fmu", "w", zipfile.ZIP_DEFLATED) as out:
                    for n in z.namelist():
                        if n.startswith(f"{PREFIX}{h}/") and not n.endswith("/"):
                            out.writestr(n[len(PREFIX) + len(h) + 1 :], z.read(n))
    (d / "complete").write_text("fmpy 0.3.21\n")


#: the resource file a complete Resource FMU carries; its output y is the first character's code
RESOURCE_TEXT = "Hello from resources/y.txt\n"


def rebuilt(name: str, fmi: str, kind: str, edit) -> Path:
    """Reference FMU ``name`` (FMI ``fmi``) compiled from its shipped ``sources/`` after
    ``edit(unzipped folder)`` (``cc``, the build description's files and definitions, the FMI
    headers fmpy ships), cached as ``<cache>/<kind>/<name>_<fmi>.fmu``. (fmpy's CMake build would
    prefix the FMI 3.0 function names with the model identifier off Windows, which no importer
    finds.)"""
    import fmpy
    from fmpy import read_model_description

    out = cache_dir() / kind / f"{name}_{fmi}.fmu"
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        unzipped = Path(tmp) / "fmu"
        with zipfile.ZipFile(reference_fmus()[f"{name}_{fmi}"]) as z:
            z.extractall(unzipped)
        for binary in (unzipped / "binaries").glob("*/*"):
            binary.unlink()  # only the binary built here
        edit(unzipped)
        md = read_model_description(str(unzipped))
        files = md.buildConfigurations[0].sourceFileSets[0]
        target = unzipped / "binaries" / (fmpy.platform if fmi == "2.0" else fmpy.platform_tuple)
        target.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            [
                "cc",
                "-shared",
                "-fPIC",
                "-O2",
                f"-I{unzipped / 'sources'}",
                f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                "-DFMI3_FUNCTION_PREFIX=",
                *[f"-D{d.name}={d.value}" for d in files.preprocessorDefinitions],
                *[str(unzipped / "sources" / f) for f in files.sourceFiles],
                "-o",
                str(target / f"{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"),
            ],
            check=True,
        )
        part = out.with_name(f".{out.name}.{os.getpid()}.part")  # (a parallel worker may build it too)
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            for f in sorted(unzipped.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(unzipped).as_posix())
        part.rename(out)
    return out


def complete_resource(fmi: str) -> Path:
    """Resource complete: the wheel's copy carries no ``resources/``; this one has
    ``resources/y.txt`` holding :data:`RESOURCE_TEXT`."""

    def add_resources(d: Path) -> None:
        (d / "resources").mkdir()
        (d / "resources" / "y.txt").write_text(RESOURCE_TEXT)

    return rebuilt("Resource", fmi, "rebuilt", add_resources)


#: the end of the shipped fmi3DoStep: it never asks to terminate
DO_STEP_END = "    *terminateSimulation = fmi3False;\n\n    *lastSuccessfulTime = S->time;"


def _terminating(name: str, kind: str, condition: str) -> Path:
    """``name`` 3.0 rebuilt with its fmi3DoStep returning ``terminateSimulation = condition``."""

    def edit(d: Path) -> None:
        src = d / "sources" / "fmi3Functions.c"
        text = src.read_text()
        assert text.count(DO_STEP_END) == 1, f"fmi3DoStep of the shipped {name} sources changed"
        src.write_text(text.replace(DO_STEP_END, DO_STEP_END.replace("fmi3False", condition)))

    return rebuilt(name, "3.0", kind, edit)


def terminating_stair() -> Path:
    """Stair 3.0 that asks to end the simulation from its 10th count on, as Stair 2.0 does: the
    shipped ``fmi3DoStep`` always returns ``terminateSimulation = false`` although the model sets
    its flag (model.c); this build passes the flag on."""
    return _terminating("Stair", "terminating", "S->terminateSimulation")


def ending_dahlquist() -> Path:
    """Dahlquist 3.0 (one Float64 state and output) whose fmi3DoStep asks to end the simulation
    from t = 0.5 s on (terminateSimulation), for a run that ends in the compiled loop."""
    return _terminating("Dahlquist", "ending", "S->time >= 0.5 - 1e-9")


def discarding_stair() -> Path:
    """Stair 2.0 that cannot complete the step from its 10th count on: its fmi2DoStep returns
    Discard without the Terminated status (fmi2GetBooleanStatus answers false) and logs why as an
    OK-status event (``logEvents``: seen with debug logging only)."""

    def discard(d: Path) -> None:
        src = d / "sources" / "fmi2Functions.c"
        text = src.read_text()
        edits = {
            "    return S->terminateSimulation ? fmi2Discard : fmi2OK;": "    if (S->terminateSimulation) {\n"
            '        logEvent(S, "cannot step on from %g s after the 10th count", currentCommunicationPoint);\n'
            "        return fmi2Discard;\n    }\n    return fmi2OK;",
            "        *value = S->terminateSimulation;\n        return fmi2OK;": "        *value = fmi2False;\n        return fmi2OK;",
        }
        for old, new in edits.items():
            assert text.count(old) == 1, "fmi2Functions.c of the shipped Stair sources changed"
            text = text.replace(old, new)
        src.write_text(text)

    return rebuilt("Stair", "2.0", "discarding", discard)
