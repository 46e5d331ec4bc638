"""Native FMI 2.0 and 3.0 co-simulation FMUs of exported controller designs: C, no Python at run time.

:func:`write_native_controller` takes the design :func:`.export_controller.export_controller`
builds (discrete A, B, C, D, sample period, ports with units, steady input) and writes an FMU of
``native/lti_controller.c`` on the frame of :mod:`.native_fmu`, the design as C constants in the
generated ``model.h``: the modelDescription of the pythonfmu (or pythonfmu3) FMU of the same
design, so the same ports, units, parameters and semantics (a different GUID). The design is also
in ``resources/`` (design.json, for the loop analysis).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .bundle import code_sources, probed_model_description, sources_digest
from .native_fmu import c_array, consecutive, write_native_fmu


def model_constants(design: dict, md: bytes) -> str:
    """The design as C constants (row-major, a state dimension of at least 1) and where its ports
    are: the first input's and the first output's value reference in ``md`` (each group
    consecutive, the u0_* parameters right after gain)."""
    n, m, p = design["states"], len(design["inputs"]), len(design["outputs"])
    ins, outs = [x["name"] for x in design["inputs"]], [x["name"] for x in design["outputs"]]
    consecutive(md, *[g for g in (ins, outs, ["gain"] + [f"u0_{x}" for x in ins]) if g])
    vr = {v.get("name"): int(v.get("valueReference")) for v in ET.fromstring(md).find("ModelVariables")}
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
        f"#define FIRST_IN {vr[ins[0]] if ins else 0}\n#define FIRST_OUT {vr[outs[0]]}\n"
        + c_array("A_", A, na * na)
        + c_array("B_", B, na * m)
        + c_array("C_", C, p * na)
        + c_array("D_", design["D"], p * m)
    )


def twin_model_description(design: dict, ident: str, fmi: int = 2) -> bytes:
    """The modelDescription the pythonfmu (``fmi`` 2) or pythonfmu3 (3) FMU of ``design`` has
    (ports, units, parameters, feedthrough), from a probe instance of its slave class in a bundle
    that carries the design."""
    sources = code_sources() + [(json.dumps(design, indent=1).encode(), "design.json")]
    name = f"ambq{'' if fmi == 2 else fmi}_{sources_digest(sources)}_{ident.lower()}"  # never a loaded FMU's bundle
    return probed_model_description(ident, "lti_controller", "LtiControllerSlave", name, sources, fmi)


def write_native_controller(design: dict, path: Path | str, ident: str, fmi: int = 2) -> Path:
    """Write the native FMI ``fmi`` (2 or 3) FMU of ``design`` (see
    :func:`.export_controller.export_controller`) at ``path``."""
    data = json.dumps(design, indent=1).encode()
    md = twin_model_description(design, ident, fmi)
    return write_native_fmu(
        path,
        ident,
        md,
        "lti_controller.c",
        model_constants(design, md),
        {f"ambx_native_{ident.lower()}/design.json": data},
        "amb-cosim export-controller --native",
    )
