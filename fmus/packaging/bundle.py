"""Build step: write our components as FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) co-simulation FMUs
for one machine, into a per-user cache shared by every working directory.

Each FMU is self-contained: its resources hold a package ``ambc_<hash>_<fmu>`` with a copy of
``components/``, the slave classes of ``fmus/slaves/`` and the machine it was built for
(``machine/``: machine.toml and one ``<role>.toml`` per data file). The hash is taken over those
sources and this script -- never over run files -- so two builds of different code or data never
share a module name in one host process, and a host needs only Python with numpy and scipy.

The cache: ``$AMB_COSIM_FMU_DIR`` or the user cache directory (platformdirs), then
``fmi<2|3>/<machine>-<hash>/<ModelIdentifier>.fmu``. A folder is complete for its hash, so
finding an FMU there is the up-to-date check.

pythonfmu writes a modelDescription without units and without ModelStructure dependencies or
InitialUnknowns; :func:`complete_model_description` adds SI ``<UnitDefinitions>``, a ``unit`` on
every Real, the outputs' direct dependencies and the InitialUnknowns, so ``fmpy validate``
passes and a master can order the feedthrough.
"""

from __future__ import annotations

import hashlib
import html
import importlib
import math
import os
import shutil
import sys
import tempfile
import tomllib
import xml.etree.ElementTree as ET
import zipfile
from contextlib import contextmanager
from pathlib import Path

# The builders are imported here, before any FMU of ours is loaded into this process: each of our
# FMUs carries a copy of pythonfmu (without its native binaries) in its resources and imports it
# by that name when it is loaded, so a later ``import pythonfmu`` would find that copy, and its
# FmuBuilder writes FMUs without binaries (seen: `amb-cosim analyze` building the controller FMU
# after loading the rotor and actuator FMUs from the cache).
import pythonfmu
import pythonfmu3

from ...models import Machine
from .native_fmu import frame_sources

#: the fmus/ folder (slaves/ beside this build/ folder) and the components it bundles
HERE = Path(__file__).resolve().parent.parent
COMPONENTS = HERE.parent / "components"
CACHE_VARIABLE = "AMB_COSIM_FMU_DIR"

#: model identifier -> (slave module, slave class, machine data role the FMU needs)
FMUS = {
    "AmbRotor": ("rotor", "RotorSlave", "rotor"),
    "AmbActuator": ("actuator", "ActuatorSlave", "actuator"),
    "AmbController": ("controller", "ControllerSlave", "controllers"),
    "AmbCompensator": ("compensator", "CompensatorSlave", "compensator"),
    "AmbVoltagePlant": ("voltage_plant", "VoltagePlantSlave", "plant"),
    "AmbServoController": ("servo_controller", "ServoControllerSlave", "servo"),
    "AmbLtiPlant": ("lti_plant", "LtiPlantSlave", "lti_plant"),
    # any controller design file (.toml with its [export] settings): written by export_controller
    "AmbDesignController": ("lti_controller", "LtiControllerSlave", "design"),
}

#: the FMUs of ours with a native (C, FMI 2.0 and 3.0) build: ``build --native``, ``run --native``
NATIVE = ("AmbRotor", "AmbActuator", "AmbController", "AmbCompensator", "AmbDesignController")
#: what the native builds are made of besides the slave and component code (their cache hash)
NATIVE_SOURCES = (
    *frame_sources(),
    HERE / "packaging" / "native_machine.py",
    HERE / "packaging" / "native_controller.py",
)

# SI base-unit exponents (kg, m, s, A, rad) and factor of each unit we use
UNITS = {
    "m": dict(m=1),
    "m/s": dict(m=1, s=-1),
    "m/s2": dict(m=1, s=-2),
    "s": dict(s=1),
    "N": dict(kg=1, m=1, s=-2),
    "N/A": dict(kg=1, m=1, s=-2, A=-1),
    "N/m": dict(kg=1, s=-2),
    "A": dict(A=1),
    "V": dict(kg=1, m=2, s=-3, A=-1),
    "V/A": dict(kg=1, m=2, s=-3, A=-2),
    "Ohm": dict(kg=1, m=2, s=-3, A=-2),
    "H": dict(kg=1, m=2, s=-2, A=-2),
    "rad": dict(rad=1),
    "rad/s": dict(rad=1, s=-1),
    "deg": dict(rad=1, factor=0.017453292519943295),
    "kg.m": dict(kg=1, m=1),
    "N.s/m": dict(kg=1, s=-1),
    "Hz": dict(s=-1),
    "kg": dict(kg=1),
    "m.s": dict(m=1, s=1),
}

#: what the host's Python needs to run our pythonfmu FMUs (their code imports these), and how it is said
HOST_NEEDS = ("numpy", "scipy")
HOST_TEXT = "this FMU runs its model in the host's Python (3.11 or newer), which needs numpy and scipy."

#: the display units of our SI units (``<DisplayUnit>``, display value = factor x value): displacements
#: in micrometres, angles in degrees, speeds in revolutions per minute
DISPLAY_UNITS = {"m": ("um", 1e6), "rad": ("deg", 180.0 / math.pi), "rad/s": ("rpm", 30.0 / math.pi)}


def machine_sources(machine: Machine) -> list[tuple[Path, str]]:
    """(file, path inside the bundle) of everything an FMU of ``machine`` carries."""
    out = code_sources()
    for name, f in machine.hashed_files():
        out.append((f, "machine/" + name))
    return out


def sources_digest(sources: list[tuple[Path | bytes, str]]) -> str:
    """12 hex digits over this build script and ``sources`` ((file or bytes, path in the bundle))."""
    h = hashlib.sha256(Path(__file__).read_bytes())  # how it is built counts too
    for f, rel in sources:
        h.update(rel.encode())
        h.update(f if isinstance(f, bytes) else f.read_bytes())
    return h.hexdigest()[:12]


def digest(machine: Machine) -> str:
    """12 hex digits over this build script, the component and slave code and the machine's data."""
    return sources_digest(machine_sources(machine))


def bundle_name(ident: str, machine: Machine, fmi: int = 2) -> str:
    """``ambc_<hash>_<fmu>`` (FMI 3: ``ambc3_...``): a package name unique to the sources, the
    machine, one FMU and its FMI version.

    One name per FMU: each FMU's entry point imports its whole bundle at load time, so no FMU
    ever resolves a submodule through the folder of another (possibly unloaded) FMU.
    """
    return f"ambc{'' if fmi == 2 else fmi}_{digest(machine)}_{ident.lower()}"


def cache_root() -> Path:
    """$AMB_COSIM_FMU_DIR, else the per-user cache directory of amb-cosim."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("amb-cosim")) / "fmus"


def cache_dir(machine: Machine, fmi: int = 2, native: bool = False) -> Path:
    """Where the FMUs of ``machine`` (current sources) live in the cache: ``fmi2/``, ``fmi3/``, or
    ``native/fmi2/``, ``native/fmi3/`` for the C builds (their hash also covers the C sources)."""
    if native:
        return (
            cache_root()
            / "native"
            / f"fmi{fmi}"
            / f"{machine.name}-{sources_digest(machine_sources(machine) + [(f, f.name) for f in NATIVE_SOURCES])}"
        )
    return cache_root() / f"fmi{fmi}" / f"{machine.name}-{digest(machine)}"


def available(machine: Machine, native: bool = False) -> list[str]:
    """Model identifiers of the FMUs ``machine`` has the data for (with a native build: ``native``)."""
    return [ident for ident, (_, _, role) in FMUS.items() if role in machine.files and (not native or ident in NATIVE)]


def code_sources() -> list[tuple[Path, str]]:
    """(file, path inside the bundle) of the code every FMU of ours carries."""
    out = [(f, "components/" + f.relative_to(COMPONENTS).as_posix()) for f in sorted(COMPONENTS.rglob("*.py"))]
    return out + [(f, "slaves/" + f.name) for f in sorted((HERE / "slaves").glob("*.py"))]


def _write_bundle(dest: Path, name: str, sources: list[tuple[Path | bytes, str]], fmi: int = 2) -> Path:
    pkg = dest / name
    for f, rel in sources:
        target = pkg / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(f, bytes):
            target.write_bytes(f)
        else:
            shutil.copy2(f, target)
    (pkg / "__init__.py").write_text('"""amb-cosim code bundled into an FMU (generated)."""\n')
    (pkg / "slaves" / "fmi_version.py").write_text(f'"""FMI version of this bundle (generated)."""\nFMI = {fmi}\n')
    return pkg


def complete_model_description(
    xml: bytes,
    units: dict[str, str],
    depends: dict[str, tuple[str, ...]],
    experiment: tuple[float, float, float] | None = None,
) -> bytes:
    """Add units (with display units), UnitDefinitions, output dependencies, InitialUnknowns and
    the DefaultExperiment (``experiment``: start time, stop time, step [s]) to a modelDescription."""
    root = ET.fromstring(xml)
    _default_experiment(root, experiment)
    mv = root.find("ModelVariables")
    index = {sv.get("name"): i + 1 for i, sv in enumerate(mv.findall("ScalarVariable"))}
    _add_units(root, [(sv.get("name"), sv.find("Real")) for sv in mv.findall("ScalarVariable")], units)
    ms = root.find("ModelStructure")
    for child in list(ms):
        ms.remove(child)
    outputs = [sv.get("name") for sv in mv.findall("ScalarVariable") if sv.get("causality") == "output"]
    if outputs:
        o = ET.SubElement(ms, "Outputs")
        for name in outputs:
            deps = " ".join(str(index[d]) for d in depends.get(name, ()))
            ET.SubElement(o, "Unknown", index=str(index[name]), dependencies=deps)
        iu = ET.SubElement(ms, "InitialUnknowns")
        for name in outputs:
            ET.SubElement(iu, "Unknown", index=str(index[name]))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


@contextmanager
def imported_bundle(tmp: Path, name: str, sources: list[tuple[Path | bytes, str]], fmi: int = 2):
    """The bundle package ``name`` of ``sources`` written under ``tmp/bundle`` and importable while
    the context lasts (its modules are dropped from ``sys.modules`` afterwards). Yields the folder
    that plays the FMU's resources."""
    _write_bundle(tmp / "bundle", name, sources, fmi)
    sys.path.insert(0, str(tmp / "bundle"))
    try:
        yield tmp / "bundle"
    finally:
        sys.path.remove(str(tmp / "bundle"))
        # (a snapshot of the names: another thread may import meanwhile, e.g. a sweep's client
        # starting its cluster while the FMUs are built)
        for m in [m for m in list(sys.modules) if m == name or m.startswith(name + ".")]:
            sys.modules.pop(m, None)


def probe_slave(ident: str, module: str, cls: str, name: str, resources: Path):
    """An instance of the slave class ``cls`` of ``slaves/<module>.py`` in the imported bundle
    ``name``, named ``ident`` like the built FMU's entry class (its modelDescription is the FMU's)."""
    slave_cls = getattr(importlib.import_module(f"{name}.slaves.{module}"), cls)
    return type(ident, (slave_cls,), {})(instance_name="probe", resources=str(resources))


def probed_model_description(
    ident: str,
    module: str,
    cls: str,
    name: str,
    sources: list[tuple[Path | bytes, str]],
    fmi: int = 2,
    experiment: tuple[float, float, float] | None = None,
) -> bytes:
    """The completed modelDescription the pythonfmu (``fmi`` 2) or pythonfmu3 (3) build of slave
    ``cls`` in ``slaves/<module>.py`` has, from a probe instance in the bundle ``name`` of
    ``sources`` (``name``: never that of a loaded FMU's bundle): what a native twin declares."""
    complete = complete_model_description if fmi == 2 else complete_model_description_3
    with (
        tempfile.TemporaryDirectory(prefix="ambx_probe_") as tmp,
        imported_bundle(Path(tmp), name, sources, fmi) as bundle,
    ):
        probe = probe_slave(ident, module, cls, name, bundle)
        xml = ET.tostring(probe.to_xml(), encoding="UTF-8", xml_declaration=True)
        return complete(xml, probe.si_units, probe.DEPENDS, experiment)


def build_fmu(
    ident: str,
    module: str,
    cls: str,
    sources: list[tuple[Path | bytes, str]],
    name: str,
    target: Path,
    fmi: int = 2,
    experiment: tuple[float, float, float] | None = None,
) -> Path:
    """Build one FMU ``target`` (model identifier ``ident``) of slave class ``cls`` in
    ``slaves/<module>.py``, its bundle package ``name`` holding ``sources`` ((file or bytes, path
    inside the bundle)); ``experiment``: its DefaultExperiment (start time, stop time, step [s]).
    Written under a temporary name and moved into place."""
    FmuBuilder = (pythonfmu if fmi == 2 else pythonfmu3).FmuBuilder
    base = f"Fmi{fmi}Slave"
    with (
        tempfile.TemporaryDirectory(prefix="ambc_build_") as tmp,
        imported_bundle(Path(tmp), name, sources, fmi) as bundle,
    ):
        tmp = Path(tmp)
        try:
            script_dir = tmp / ident
            script_dir.mkdir()
            # the entry module is imported by this name into the host process: unique per
            # build, FMU and FMI version (two builds of AmbRotor must never share it)
            script = script_dir / f"{name}_entry.py"
            script.write_text(
                f'"""FMU entry point {ident} (generated by amb-cosim)."""\n'
                f"import sys\n\n"
                f"try:\n"
                f"    # pythonfmu's loader finds the class below by its base's name, {base}\n"
                f"    from {name}.slaves.{module} import {cls} as {base}\n"
                f"except ModuleNotFoundError as e:  # a package the host's Python lacks: say which\n"
                f"    _package = (e.name or '').split('.')[0]\n"
                f"    if _package not in {HOST_NEEDS!r}:\n"
                f"        raise\n"
                f"    _why = {f'{ident}: {HOST_TEXT} It lacks '!r} + _package + ': pip install ' + _package\n"
                f"    print(_why, file=sys.stderr)  # (the FMI log shows it only with logging on)\n"
                f"    from {'pythonfmu' if fmi == 2 else 'pythonfmu3'} import {base} as _Base\n\n"
                f"    class {base}(_Base):  # a stand-in that refuses to be instantiated, saying why\n"
                f"        # (an import error here would crash a pythonfmu3 host instead)\n"
                f"        def __init__(self, **kwargs):\n"
                f"            raise ModuleNotFoundError(_why)\n\n"
                f"        def do_step(self, current_time, step_size):\n"
                f"            return False\n\n\n"
                f"class {ident}({base}):\n    pass\n\n\n"
                f"# The pythonfmu 0.7 native loader releases this module's dict once too often;\n"
                f"# with no function holding the dict as its globals, that frees it while the\n"
                f"# module is still in sys.modules (heap corruption when the next FMU loads).\n"
                f"# This self-reference keeps it alive.\n"
                f"_GLOBALS_PIN = globals()\n"
            )
            probe = probe_slave(ident, module, cls, name, bundle)
            out_dir = tmp / "out"
            out_dir.mkdir()
            # pythonfmu takes the .fmu path, pythonfmu3 the folder
            out = Path(
                FmuBuilder.build_FMU(
                    script, dest=out_dir / f"{ident}.fmu" if fmi == 2 else out_dir, project_files=[bundle / name]
                )
            )
            _check_binaries(out, ident)
            _rewrite_model_description(out, probe.si_units, probe.DEPENDS, fmi, experiment)
            target.parent.mkdir(parents=True, exist_ok=True)
            part = target.with_name(f".{target.name}.{os.getpid()}.part")
            shutil.move(str(out), part)
            os.replace(part, target)
        finally:
            sys.modules.pop(f"{name}_entry", None)
    return target


def _check_binaries(fmu: Path, ident: str) -> None:
    """Refuse an FMU the builder wrote without native binaries (a pythonfmu imported from an FMU's
    resources instead of the installed package)."""
    with zipfile.ZipFile(fmu) as z:
        if not any(n.startswith("binaries/") and not n.endswith("/") for n in z.namelist()):
            raise RuntimeError(
                f"building {ident}: the FMU builder wrote no binaries (pythonfmu imported from "
                f"{pythonfmu.__file__}, pythonfmu3 from {pythonfmu3.__file__})"
            )


def _rewrite_model_description(fmu: Path, units, depends, fmi: int, experiment) -> None:
    """The pythonfmu build's modelDescription completed, its description saying what the host's
    Python needs, and a documentation page saying it too."""
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                complete = complete_model_description if fmi == 2 else complete_model_description_3
                root = ET.fromstring(complete(data, units, depends, experiment))
                described = (root.get("description") or "").rstrip(". ")
                root.set("description", f"{described}. {HOST_TEXT[0].upper()}{HOST_TEXT[1:-1]}".lstrip(". "))
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
                title = root.get("modelName")
            zout.writestr(item, data)
        page = "documentation/_main.html" if fmi == 2 else "documentation/index.html"  # (FMI 2.0, 3.0)
        zout.writestr(page, _documentation(title, described))
    tmp.replace(fmu)


def _documentation(title: str, description: str) -> str:
    """The FMU's documentation page: what it is and what its host needs."""
    return (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{title}</title></head><body>\n'
        f"<h1>{title}</h1>\n<p>{html.escape(description)} (amb-cosim).</p>\n"
        f"<h2>What the host needs</h2>\n<p>{html.escape(HOST_TEXT[0].upper() + HOST_TEXT[1:])} "
        "Install them into that Python with <code>pip install numpy scipy</code>; without them the "
        "FMU fails to instantiate and names the missing package on standard error (and in the FMI "
        "log, with logging on). The native (C) builds of amb-cosim need no Python.</p>\n</body></html>\n"
    )


def _default_experiment(root: ET.Element, experiment: tuple[float, float, float] | None) -> None:
    """The ``<DefaultExperiment>`` (start time, stop time, step [s]), before the variables."""
    for old in root.findall("DefaultExperiment"):
        root.remove(old)
    if experiment is not None:
        start, stop, step = experiment
        de = ET.Element("DefaultExperiment", startTime=repr(start), stopTime=repr(stop), stepSize=repr(step))
        root.insert(list(root).index(root.find("ModelVariables")), de)


def _add_units(root: ET.Element, reals: list[tuple[str, ET.Element | None]], units: dict[str, str]) -> None:
    """Set ``unit`` (and ``displayUnit``, :data:`DISPLAY_UNITS`) on each (name, real element) and
    add the <UnitDefinitions> they use."""
    used = set()
    for name, el in reals:
        unit = units.get(name, "")
        if el is not None and unit:
            if unit not in UNITS:
                raise ValueError(f"unit {unit!r} of {name} has no definition")
            el.set("unit", unit)
            if unit in DISPLAY_UNITS:
                el.set("displayUnit", DISPLAY_UNITS[unit][0])
            used.add(unit)
    if used:
        ud = ET.Element("UnitDefinitions")
        for u in sorted(used):
            e = ET.SubElement(ud, "Unit", name=u)
            ET.SubElement(e, "BaseUnit", {k: repr(v) if k == "factor" else str(v) for k, v in UNITS[u].items()})
            if u in DISPLAY_UNITS:
                ET.SubElement(e, "DisplayUnit", name=DISPLAY_UNITS[u][0], factor=repr(DISPLAY_UNITS[u][1]))
        # UnitDefinitions goes after CoSimulation (before TypeDefinitions/LogCategories/DefaultExperiment)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, ud)


def complete_model_description_3(
    xml: bytes,
    units: dict[str, str],
    depends: dict[str, tuple[str, ...]],
    experiment: tuple[float, float, float] | None = None,
) -> bytes:
    """FMI 3.0 (pythonfmu3): add units (with display units), UnitDefinitions, the outputs' direct
    dependencies and the DefaultExperiment; declare the variable communication step size our
    slaves handle (as their FMI 2.0 twins do).

    In FMI 3 dependencies are value references; ``dependencies=""`` declares none.
    """
    root = ET.fromstring(xml)
    root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "true")
    _default_experiment(root, experiment)
    mv = root.find("ModelVariables")
    vr = {v.get("name"): v.get("valueReference") for v in mv}
    _add_units(root, [(v.get("name"), v if v.tag == "Float64" else None) for v in mv], units)
    name_of = {r: n for n, r in vr.items()}
    for o in root.find("ModelStructure").findall("Output"):
        o.set("dependencies", " ".join(vr[d] for d in depends.get(name_of[o.get("valueReference")], ())))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def carried_data(fmu: Path | str, role: str) -> dict:
    """The machine data ``role`` (e.g. ``rotor``, or ``machine``) an FMU of ours carries."""
    with zipfile.ZipFile(fmu) as z:
        names = [n for n in z.namelist() if n.startswith("resources/ambc") and n.endswith(f"/machine/{role}.toml")]
        if not names:
            raise ValueError(f"{fmu} carries no {role} data (not one of our FMUs, or built without it)")
        return tomllib.loads(z.read(names[0]).decode())
