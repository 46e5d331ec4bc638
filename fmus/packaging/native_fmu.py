"""Native FMI 2.0 and FMI 3.0 co-simulation FMUs: C, no Python at run time.

Every native FMU of ours is the same frame: ``native/frame.c`` (values, starts, checks and
stepping over the model hooks of ``native/amb_native.h``), one FMI shell (``native/fmi2_shell.c``
or ``native/fmi3_shell.c``: the API of that version over the frame), ``native/linalg.c``
(products, matrix exponential, solves), one model file (``native/rotor.c``, ``actuator.c``, ...)
and a generated ``model.h``: the variable table read from the FMU's modelDescription (value
references, kinds, causalities, start values, one ``VR_<name>`` per variable) followed by the
model's numbers as C constants. The modelDescription is that of the pythonfmu (FMI 2.0) or
pythonfmu3 (FMI 3.0) twin, so ports, units, parameters and value references are the same and a
system swaps one for the other; only the GUID or instantiation token and generationTool differ.

:func:`write_native_fmu` compiles the sources with the system C compiler (``$CC`` or ``cc``,
linked against the C library and libm only) and zips the FMU with ``sources/`` (every C file,
``model.h``, the FMI headers of fmpy) and ``sources/buildDescription.xml``, so another platform
rebuilds it (e.g. fmpy's ``build_platform_binary``).
"""

from __future__ import annotations

import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

NATIVE = Path(__file__).resolve().parent.parent / "native"
FRAME = ("frame.c", "linalg.c")  # compiled into every native FMU, with its FMI shell and the model file
SHELLS = {2: "fmi2_shell.c", 3: "fmi3_shell.c"}
HEADERS = ("amb_native.h", "amb_frame.h")
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
#: the variable kinds of model.h: 'r' Real (FMI 2.0) / Float64 (FMI 3.0), 'b' Boolean, 's' String,
#: 'i' an FMI 2.0 Integer or Enumeration (listed; the frame reads and writes none)
KINDS = {"Real": "r", "Float64": "r", "Boolean": "b", "String": "s", "Integer": "i", "Enumeration": "i"}
CAUSALITIES = {
    "input": "i",
    "output": "o",
    "parameter": "p",
    "calculatedParameter": "c",
    "local": "l",
    "independent": "t",
}


def frame_sources() -> list[Path]:
    """Every C source and header a native FMU is built from (for the build cache's hash)."""
    return sorted(NATIVE.glob("*.c")) + sorted(NATIVE.glob("*.h")) + [Path(__file__)]


def fmi_header_dir() -> Path:
    """The FMI 2.0 and 3.0 headers of the installed fmpy."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def platform_folder(fmi: int = 2) -> str:
    """The binaries folder of this platform: FMI 2.0's linux64, darwin64, win64; FMI 3.0's
    platform tuple (x86_64-linux, aarch64-darwin, x86_64-windows, ...)."""
    system = {"linux": "linux", "darwin": "darwin", "win32": "win"}.get(sys.platform, sys.platform)
    if fmi == 2:
        return system + ("64" if sys.maxsize > 2**32 else "32")
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    return f"{arch}-{'windows' if system == 'win' else system}"


def c_name(name: str) -> str:
    """The C identifier of a variable name: ``VR_`` + the name with every other character as ``_``."""
    return "VR_" + re.sub(r"\W", "_", name)


def c_array(name: str, values, size: int | None = None, ctype: str = "double") -> str:
    """``static const <ctype> name[size] = {...};`` (at least one element; doubles round-trip exactly)."""
    v = list(np.ravel(values)) if ctype == "double" else list(values)
    n = max(size if size is not None else len(v), 1)
    if ctype == "double":
        text = [repr(float(x)) for x in v] + ["0.0"] * (n - len(v))
    else:
        text = [str(x) for x in v] + ["0"] * (n - len(v))
    return f"static const {ctype} {name}[{n}] = {{{', '.join(text)}}};\n"


def c_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def fmi_version(model_description: bytes) -> int:
    """2 or 3: the FMI version a modelDescription declares."""
    return int(ET.fromstring(model_description).get("fmiVersion", "2.0").split(".")[0])


def _variables(root: ET.Element):
    """(name, kind tag, causality, start text, value reference) of every variable, FMI 2.0 or 3.0."""
    for var in root.find("ModelVariables"):
        typ = next(iter(var)) if var.tag == "ScalarVariable" else var  # FMI 2.0: the type is a child
        start = typ.get("start")
        if start is None and typ.find("Start") is not None:  # an FMI 3.0 String's start
            start = typ.find("Start").get("value")
        yield var.get("name"), typ.tag, var.get("causality", "local"), start, int(var.get("valueReference"))


def variable_table(model_description: bytes) -> str:
    """The generated header's first part: NVARS, VAR_KIND, VAR_CAUS, VAR_START, STR_START and a
    ``#define VR_<name> <value reference>`` per variable. Value references must be 0..N-1."""
    rows = {}
    for name, tag, causality, start, vr in _variables(ET.fromstring(model_description)):
        if tag not in KINDS:
            raise ValueError(f"variable {name}: a native FMU has no {tag} variables")
        rows[vr] = (name, KINDS[tag], CAUSALITIES[causality], start)
    n = len(rows)
    if sorted(rows) != list(range(n)):
        raise ValueError("a native FMU needs the value references 0..N-1, one variable each")
    names = [rows[i][0] for i in range(n)]
    if len({c_name(x) for x in names}) != n:
        raise ValueError("two variable names map to the same C identifier")
    starts, strings = [], []
    for i in range(n):
        _, kind, _, start = rows[i]
        if kind == "b":
            starts.append(1.0 if start in ("true", "1") else 0.0)
        elif kind == "r" and start is not None:
            starts.append(float(start))
        else:
            starts.append(0.0)
        strings.append(c_string(start) if kind == "s" and start is not None else "NULL")
    return (
        f"#define NVARS {n}\n"
        + "".join(f"#define {c_name(rows[i][0])} {i}\n" for i in range(n))
        + f"static const char VAR_KIND[NVARS] = {{{', '.join(repr(rows[i][1]) for i in range(n))}}};\n"
        + f"static const char VAR_CAUS[NVARS] = {{{', '.join(repr(rows[i][2]) for i in range(n))}}};\n"
        + c_array("VAR_START", starts, n)
        + f"static const char *const STR_START[NVARS] = {{{', '.join(strings)}}};\n"
    )


def consecutive(model_description: bytes, *groups: list[str]) -> None:
    """Refuse a modelDescription whose named variable groups are not at consecutive value
    references (the model files address e.g. F_1x .. F_2y as VR_F_1x + k)."""
    root = ET.fromstring(model_description)
    vr = {sv.get("name"): int(sv.get("valueReference")) for sv in root.find("ModelVariables")}
    for g in groups:
        refs = [vr[x] for x in g]
        if refs != list(range(refs[0], refs[0] + len(refs))):
            raise ValueError(f"variables {g} are not at consecutive value references")


def build_description(ident: str, sources: list[str]) -> bytes:
    """sources/buildDescription.xml (the FMI 3.0 build description, which FMI 2.0.4 adopted)."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    cfg = ET.SubElement(root, "BuildConfiguration", modelIdentifier=ident)
    fs = ET.SubElement(cfg, "SourceFileSet", language="C99")
    for s in sources:
        ET.SubElement(fs, "SourceFile", name=s)
    ET.SubElement(cfg, "Library", name="m", description="the C math library (libm)")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def compile_binary(sources: Path, files: list[str], ident: str, out: Path) -> Path:
    """Compile ``files`` of ``sources`` into the shared library ``out/<ident>.so|.dylib|.dll`` with $CC or cc."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise ValueError("a native FMU needs a C compiler: none found ($CC, cc, gcc, clang)")
    ext = {"darwin": ".dylib", "win32": ".dll"}.get(sys.platform, ".so")
    lib = out / f"{ident}{ext}"
    out.mkdir(parents=True, exist_ok=True)
    cmd = [
        cc,
        "-std=c99",
        "-O2",
        "-fPIC",
        "-shared",
        "-I",
        str(sources),
        *[str(sources / f) for f in files],
        "-o",
        str(lib),
        "-lm",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise ValueError(f"compiling {ident} failed ({' '.join(cmd)}):\n{r.stderr.strip()}")
    return lib


def write_native_fmu(
    path: Path | str,
    ident: str,
    model_description: bytes,
    model_file: str,
    constants: str,
    resources: dict[str, bytes],
    tool: str,
) -> Path:
    """Write the native FMU ``path`` (model identifier ``ident``) of ``native/<model_file>``.

    ``model_description``: the twin's modelDescription.xml, FMI 2.0 or 3.0 (its GUID or
    instantiation token is replaced; the FMU's FMI version is the one it declares);
    ``constants``: the model's C constants for model.h; ``resources``: files (path inside
    ``resources/`` -> bytes), e.g. the machine data for the analysis; ``tool``: the
    generationTool. Written to a temporary name first and moved into place.
    """
    path = Path(path)
    fmi = fmi_version(model_description)
    files = [*FRAME, SHELLS[fmi], model_file]
    h = hashlib.sha256(ident.encode() + model_description + constants.encode())
    for f in files + list(HEADERS):
        h.update((NATIVE / f).read_bytes())
    token = "{" + str(uuid.UUID(h.hexdigest()[:32], version=5)) + "}"
    root = ET.fromstring(model_description)
    root.set("guid" if fmi == 2 else "instantiationToken", token)
    root.set("generationTool", tool)
    root.attrib.pop("generationDateAndTime", None)
    cs = root.find("CoSimulation")
    cs.set("needsExecutionTool", "false")  # (the twin's says true: it needs a Python)
    for old in cs.findall("SourceFiles"):
        cs.remove(old)
    if fmi == 2:  # FMI 2.0's source list (FMI 3.0 has only sources/buildDescription.xml)
        sf = ET.SubElement(cs, "SourceFiles")
        for f in files:
            ET.SubElement(sf, "File", name=f)
    ET.indent(root)
    md = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    header = (
        f"/* generated by amb-cosim ({tool}): the variables and numbers of {ident} */\n"
        f"#ifndef MODEL_H\n#define MODEL_H\n#define MODEL_TOKEN {c_string(token)}\n"
        + variable_table(md)
        + constants
        + "#endif\n"
    )
    with tempfile.TemporaryDirectory(prefix="ambx_native_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for f in files + list(HEADERS):
            shutil.copy2(NATIVE / f, src / f)
        for f in FMI_HEADERS[fmi]:
            shutil.copy2(fmi_header_dir() / f, src / f)
        (src / "model.h").write_text(header)
        (src / "buildDescription.xml").write_bytes(build_description(ident, files))
        binaries = f"binaries/{platform_folder(fmi)}"
        lib = compile_binary(src, files, ident, Path(tmp) / binaries)
        part = path.with_name(f".{path.name}.{os.getpid()}.part")
        path.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            z.write(lib, f"{binaries}/{lib.name}")
            for f in sorted(src.iterdir()):
                z.write(f, f"sources/{f.name}")
            for name, data in sorted(resources.items()):
                z.writestr(f"resources/{name}", data)
        os.replace(part, path)
    return path
