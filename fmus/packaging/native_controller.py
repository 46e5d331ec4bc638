"""Native FMI 2.0 co-simulation FMUs of exported controller designs: C, no Python at run time.

:func:`write_native_controller` takes the design :func:`.export_controller.export_controller`
builds (discrete A, B, C, D, sample period, ports with units, steady input) and writes an FMU of
``native/lti_controller.c`` on the frame of :mod:`.native_fmu`, the design as C constants in the
generated ``model.h``: the same ports, units, parameters and semantics as the pythonfmu FMU of the
same design (a different GUID). The design is also in ``resources/`` (design.json, for the loop
analysis).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .bundle import _add_units
from .native_fmu import c_array, write_native_fmu


def model_constants(design: dict) -> str:
    """The design as C constants (row-major, a state dimension of at least 1)."""
    n, m, p = design["states"], len(design["inputs"]), len(design["outputs"])
    na = max(n, 1)
    A = np.zeros((na, na))
    B = np.zeros((na, m))
    C = np.zeros((p, na))
    if n:
        A[:n, :n] = np.reshape(design["A"], (n, n))
        B[:n, :] = np.reshape(design["B"], (n, m))
        C[:, :n] = np.reshape(design["C"], (p, n))
    return (
        f"#define NX {n}\n#define NU {m}\n#define NY {p}\n#define DT {design['dt']!r}\n"
        + c_array("A_", A, na * na)
        + c_array("B_", B, na * m)
        + c_array("C_", C, p * na)
        + c_array("D_", design["D"], p * m)
    )


def model_description(design: dict, ident: str) -> bytes:
    """modelDescription.xml: the ports of the pythonfmu twin, with units and feedthrough (the GUID
    is set by the writer)."""
    ins, outs = design["inputs"], design["outputs"]
    m, p = len(ins), len(outs)
    D = np.reshape(design["D"], (p, m))
    root = ET.Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=ident,
        guid="",
        generationTool="",
        variableNamingConvention="structured",
        description=design["description"],
        author="amb-cosim",
        license="MIT",
    )
    ET.SubElement(
        root,
        "CoSimulation",
        modelIdentifier=ident,
        canHandleVariableCommunicationStepSize="true",
        canInterpolateInputs="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canGetAndSetFMUstate="false",
        canSerializeFMUstate="false",
        canNotUseMemoryManagementFunctions="true",
    )
    mv = ET.SubElement(root, "ModelVariables")
    reals, units = [], {}

    def var(name, vr, description, causality, unit, start=None, variability=None):
        sv = ET.SubElement(
            mv,
            "ScalarVariable",
            name=name,
            valueReference=str(vr),
            description=description,
            causality=causality,
            **({"variability": variability} if variability else {}),
        )
        reals.append((name, ET.SubElement(sv, "Real", {} if start is None else {"start": repr(float(start))})))
        units[name] = unit

    for j, x in enumerate(ins):
        var(x["name"], j, x["description"], "input", x["unit"], 0.0)
    for i, x in enumerate(outs):
        var(x["name"], m + i, x["description"], "output", x["unit"])
    var("gain", m + p, "factor multiplying every output", "parameter", "", 1.0, "tunable")
    for j, (x, u0) in enumerate(zip(ins, design["steady_input"])):
        var(
            f"u0_{x['name']}",
            m + p + 1 + j,
            f"constant {x['name']} the controller state starts in equilibrium for",
            "parameter",
            x["unit"],
            u0,
            "fixed",
        )
    _add_units(root, reals, units)  # unit attributes and <UnitDefinitions>, as for our other FMUs
    ms = ET.SubElement(root, "ModelStructure")
    o = ET.SubElement(ms, "Outputs")
    for i in range(p):
        ET.SubElement(
            o, "Unknown", index=str(m + i + 1), dependencies=" ".join(str(j + 1) for j in range(m) if D[i, j] != 0)
        )
    iu = ET.SubElement(ms, "InitialUnknowns")
    for i in range(p):
        ET.SubElement(iu, "Unknown", index=str(m + i + 1))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def write_native_controller(design: dict, path: Path | str, ident: str) -> Path:
    """Write the native FMU of ``design`` (see :func:`.export_controller.export_controller`) at ``path``."""
    data = json.dumps(design, indent=1).encode()
    return write_native_fmu(
        path,
        ident,
        model_description(design, ident),
        "lti_controller.c",
        model_constants(design),
        {f"ambx_native_{ident.lower()}/design.json": data},
        "amb-cosim export-controller --native",
    )
