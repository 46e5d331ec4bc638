"""Export a run's system as an SSP 1.0 archive (``.ssp``) that other SSP tools load.

The archive holds ``SystemStructure.ssd``, the FMUs under ``resources/`` and, per component,
its parameter values as an SSV file (``resources/<component>.ssv``) bound by
``ssd:ParameterBinding source=...``, each set named ``run``: the ``.ssd`` bindings, the run file's ``[parameters]``
and the start values of a levitated start (computed here, so that another master starts
from the same equilibrium without knowing about it). ``ssd:Units`` defines every unit the
connectors name (SI base-unit exponents and factor). ``DefaultExperiment`` carries the run's
start and stop time, and an Open Simulation Platform annotation its macro step.

Not expressible in SSP and therefore not exported: the run's events (hammer impulses,
ramps, ...), its input tables and per-instance step multiples; :func:`export_ssp` reports what it left out.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .config.runfile import read_run
from .errors import UserError
from .load.fmu import UnitDef
from .load.si_units import BASE_UNITS, parse_unit
from .load.ssp import NS
from .run import Extensions, check_output, load, run_inputs

OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
# every component's ParameterSet carries this name: masters that apply parameter sets by name
# (ecos: ``EcosSimulation.init(parameter_set="run")``) apply all of them at once
PARAMETER_SET = "run"
_TAG = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
for _prefix, _uri in {**NS, "osp": OSP_NS}.items():  # the prefixes written out
    ET.register_namespace(_prefix, _uri)


def _ssd(tag: str) -> str:
    return f"{{{NS['ssd']}}}{tag}"


def _ssv(tag: str) -> str:
    return f"{{{NS['ssv']}}}{tag}"


def _ssc(tag: str) -> str:
    return f"{{{NS['ssc']}}}{tag}"


def _typed(parent: ET.Element, var, value) -> None:
    """<ssv:Real value=..> etc. for ``value`` of FMU variable ``var``."""
    kind = var.kind
    if kind not in _TAG:
        raise UserError(f"{var.name}: a {var.type} value cannot be written to SSP")
    el = ET.SubElement(parent, _ssv(_TAG[kind]))
    if kind == "real":
        el.set("value", repr(float(value)))
    elif kind == "integer":
        el.set("value", str(int(value)))
    elif kind == "boolean":
        el.set("value", "true" if value else "false")
    else:
        el.set("value", str(value))


def _parameter_set(name: str, values: dict, fmu) -> bytes:
    root = ET.Element(_ssv("ParameterSet"), {"version": "1.0", "name": name})
    params = ET.SubElement(root, _ssv("Parameters"))
    for p, v in values.items():
        el = ET.SubElement(params, _ssv("Parameter"), {"name": p})
        _typed(el, fmu.var(p), v)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root)


def export_ssp(
    run: Path | str,
    output: Path | str,
    swap: dict[str, Path] | None = None,
    extensions: Extensions = Extensions(),
    strict: bool = False,
    external_fmus: bool = False,
) -> dict:
    """Write ``output`` (.ssp) for run file ``run``; returns what went in and what was left out.
    ``external_fmus`` as in :func:`.run.load`."""
    cfg = read_run(run)
    output = Path(output)
    check_output(output, run_inputs(cfg) + [Path(p) for p in (swap or {}).values()], new_folder=True)
    sim = load(cfg, swap=swap, extensions=extensions, strict=strict, external_fmus=external_fmus)
    system = sim.system
    try:
        st = system.structure
        root = ET.Element(_ssd("SystemStructureDescription"), {"version": "1.0", "name": st.name})
        sysel = ET.SubElement(root, _ssd("System"), {"name": st.name})
        elements = ET.SubElement(sysel, _ssd("Elements"))
        files: dict[str, Path] = {}  # archive path -> FMU file
        ssv: dict[str, bytes] = {}
        n_params = 0
        for name, inst in system.instances.items():
            n_params += _component(elements, sim, name, inst, files, ssv)
        cel = ET.SubElement(sysel, _ssd("Connections"))
        for l in system.links:
            ET.SubElement(
                cel,
                _ssd("Connection"),
                {"startElement": l.src, "startConnector": l.src_var, "endElement": l.dst, "endConnector": l.dst_var},
            )
        undefined = _units(root, system)
        exp = ET.SubElement(
            root, _ssd("DefaultExperiment"), {"startTime": repr(cfg.start_time), "stopTime": repr(cfg.stop_time)}
        )
        ann = ET.SubElement(
            ET.SubElement(exp, _ssd("Annotations")), _ssc("Annotation"), {"type": "com.opensimulationplatform"}
        )
        ET.SubElement(
            ET.SubElement(ann, f"{{{OSP_NS}}}Algorithm"),
            f"{{{OSP_NS}}}FixedStepAlgorithm",
            {"baseStepSize": repr(cfg.step)},
        )
        ET.indent(root)
        ssd = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root)
        check_output(output, list(files.values()), new_folder=True)  # the FMUs the .ssd named
    finally:
        system.close()
    output.parent.mkdir(parents=True, exist_ok=True)
    tmp = output.with_name(output.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        for arc, f in files.items():
            z.write(f, arc)
        for arc, data in ssv.items():
            z.writestr(arc, data)
    tmp.replace(output)
    return {
        "file": output,
        "components": list(system.structure.components),
        "fmus": sorted(files),
        "parameters": n_params,
        "parameter_set": PARAMETER_SET,
        "connections": len(system.links),
        "step": cfg.step,
        "left_out": _left_out(cfg, sim.mult) + undefined,
    }


def _component(elements: ET.Element, sim, name: str, inst, files: dict[str, Path], ssv: dict[str, bytes]) -> int:
    """Add instance ``name`` as an ``ssd:Component`` with its connectors; its FMU goes into
    ``files`` (archive path -> file), its parameter values into ``ssv`` (archive path -> .ssv).
    Returns the number of parameter values bound."""
    arc = f"resources/{inst.path.name}"
    if arc in files and files[arc].resolve() != inst.path.resolve():
        arc = f"resources/{name}_{inst.path.name}"
    files[arc] = inst.path
    comp = ET.SubElement(
        elements, _ssd("Component"), {"name": name, "type": "application/x-fmu-sharedlibrary", "source": arc}
    )
    conns = ET.SubElement(comp, _ssd("Connectors"))
    for v in inst.variables.values():
        if v.causality in ("input", "output") and v.kind in _TAG:
            k = ET.SubElement(conns, _ssd("Connector"), {"name": v.name, "kind": v.causality})
            _typed_connector(k, v)
    values = {p: v for p, v in sim.system.structure.components[name].parameters.items() if p in inst.variables}
    values.update(sim.parameters.get(name, {}))
    values.update(sim.start_values.get(name, {}))
    if values:
        ssv[f"resources/{name}.ssv"] = _parameter_set(PARAMETER_SET, values, inst)
        binds = ET.SubElement(comp, _ssd("ParameterBindings"))
        ET.SubElement(binds, _ssd("ParameterBinding"), {"source": f"resources/{name}.ssv"})
    return len(values)


def _units(root: ET.Element, system) -> list[str]:
    """``ssd:Units``: every unit a connector names, with its SI base-unit exponents and factor (as
    the FMU defines it, else read from the name, :func:`.load.si_units.parse_unit`); returns what
    could not be defined."""
    used: dict[str, UnitDef | None] = {}
    for inst in system.instances.values():
        for v in inst.variables.values():
            if v.causality in ("input", "output") and v.kind == "real" and v.unit and used.get(v.unit) is None:
                used[v.unit] = v.unit_def or parse_unit(v.unit)
    if used:
        units = ET.SubElement(root, _ssd("Units"))
        for name, d in sorted(used.items()):
            if d is None:
                continue
            base = {b: str(e) for b, e in zip(BASE_UNITS, d.exponents) if e}
            if d.factor != 1.0:
                base["factor"] = repr(d.factor)
            if d.offset != 0.0:
                base["offset"] = repr(d.offset)
            ET.SubElement(ET.SubElement(units, _ssc("Unit"), {"name": name}), _ssc("BaseUnit"), base)
    return [f"unit {u!r}: not read as SI units, left out of ssd:Units" for u, d in sorted(used.items()) if d is None]


def _left_out(cfg, mult: dict[str, int]) -> list[str]:
    """What of the run an SSP archive cannot hold: its events, input tables and step multiples."""
    left_out = [e.describe() for e in cfg.events]
    left_out += [f"input table {i.table.file.name} ({', '.join(i.table.columns)})" for i in cfg.inputs]
    if any(m != 1 for m in mult.values()):
        left_out.append("step multiples " + ", ".join(f"{n}={m}" for n, m in mult.items() if m != 1))
    return left_out


def _typed_connector(el: ET.Element, var) -> None:
    kind = var.kind
    t = ET.SubElement(el, _ssc(_TAG[kind]))
    if kind == "real" and var.unit:
        t.set("unit", var.unit)
