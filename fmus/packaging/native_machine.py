"""Native (C) builds of a machine's FMUs, FMI 2.0 or 3.0: the rotor, the actuator, the position
controller and the unbalance compensator, each the twin of its pythonfmu (or pythonfmu3) FMU.

:func:`write_native_machine_fmu` takes the modelDescription of the twin from the slave
class itself (a probe instance over the machine's data, as the pythonfmu build makes it: the same
variables, value references, units, starts and dependencies), generates the machine's numbers as
C constants (:data:`MODELS`: model file and constants per model identifier) and writes the FMU
with :func:`.native_fmu.write_native_fmu`. The machine's data files also go into the FMU's
resources (``resources/ambc_native_<fmu>/machine/``), so the analysis reads them as it reads a
pythonfmu FMU's; the FMU itself never opens a file.
"""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ...components import CHANNELS
from ...components.actuator import ActuatorParams
from ...components.compensator import CompensatorParams
from ...components.controllers.position import ControllerDesign
from ...components.rotor import RotorModel
from ...models import Machine
from .bundle import FMUS, digest, machine_sources, probed_model_description
from .native_fmu import c_array, c_string, consecutive, write_native_fmu


def _rotor(data: dict, md: bytes) -> str:
    m = RotorModel.from_dict(data["rotor"])
    # the balancing planes as the twin names them: its unbalance_<plane>_phase parameters, in order
    names = [sv.get("name") for sv in ET.fromstring(md).find("ModelVariables")]
    planes = [
        n[len("unbalance_") : -len("_phase")] for n in names if n.startswith("unbalance_") and n.endswith("_phase")
    ]
    consecutive(md, *[[f"{p}_{c}" for c in CHANNELS] for p in ("F", "Fd", "y", "p", "v")])
    return (
        f"#define NM {m.n}\n#define NPL {m.B_bal.shape[1]}\n"
        + c_array("M_", m.M)
        + c_array("K_", m.K)
        + c_array("D_", m.D)
        + c_array("G_", m.G)
        + c_array("BB_", m.B_b)
        + c_array("BBAL_", m.B_bal)
        + c_array("CS_", m.C_S)
        + c_array("MG_", m.gravity_modal_mass)
        + c_array("VR_UNB", [f"VR_unbalance_{p}" for p in planes], ctype="int")
        + c_array("VR_UNB_PH", [f"VR_unbalance_{p}_phase" for p in planes], ctype="int")
    )


def _actuator(data: dict, md: bytes) -> str:
    p = ActuatorParams.from_dict(data["actuator"])
    consecutive(
        md,
        *[
            [f"{x}_{c}" for c in CHANNELS]
            for x in ("i_ref", "p", "v", "F", "i_up", "i_dn", "V_up", "V_dn", "sat", "i_ref0")
        ],
    )
    return f"#define SATURATION_ORDER {float(p.saturation_order)!r}\n#define I_FMAX {float(p.i_fmax)!r}\n"


def _controller(data: dict, md: bytes) -> str:
    consecutive(md, *[[f"{x}_{c}" for c in CHANNELS] for x in ("y", "i_ref", "u0")])
    designs = [(name, ControllerDesign.from_dict(name, d).continuous()) for name, d in data["controllers"].items()]
    nx = [A.shape[0] for _, (A, *_) in designs]
    off = np.concatenate([[0], np.cumsum(nx)[:-1]]).astype(int)
    aoff = np.concatenate([[0], np.cumsum(np.square(nx))[:-1]]).astype(int)

    def cat(k: int) -> np.ndarray:
        """Matrix k (A, B, C, D) of every design, flattened one after another."""
        return np.concatenate([np.ravel(d[k]) for _, d in designs] or [np.zeros(1)])

    return (
        f"#define NDES {len(designs)}\n#define NXMAX {max(nx, default=0)}\n"
        + f"static const char *const DES_NAME[{max(len(designs), 1)}] = {{{', '.join(c_string(n) for n, _ in designs) or 'NULL'}}};\n"
        + c_array("DES_NX", nx, ctype="int")
        + c_array("DES_OFFSET", off.tolist(), ctype="int")
        + c_array("DES_AOFF", aoff.tolist(), ctype="int")
        + c_array("DES_A", cat(0))
        + c_array("DES_B", cat(1))
        + c_array("DES_C", cat(2))
        + c_array("DES_D", cat(3))
    )


def _compensator(data: dict, md: bytes) -> str:
    p = CompensatorParams.from_dict(data["compensator"])
    consecutive(md, *[[f"{x}_{c}" for c in CHANNELS] for x in ("y", "yc", "yS_re", "yS_im", "uS_re", "uS_im")])
    return (
        f"#define F_FILTER {float(p.f_filter)!r}\n#define ZETA_FILTER {float(p.zeta_filter)!r}\n"
        f"#define INTERVAL {float(p.interval)!r}\n#define NBANDS {len(p.bands)}\n"
        + c_array("BAND_FROM", [b[0] for b in p.bands])
        + c_array("BAND_ABS", [b[1] for b in p.bands])
        + c_array("BAND_DEG", [b[2] for b in p.bands])
    )


#: model identifier -> (model file in native/, constants of model.h from the machine data and the modelDescription)
MODELS = {
    "AmbRotor": ("rotor.c", _rotor),
    "AmbActuator": ("actuator.c", _actuator),
    "AmbController": ("position_controller.c", _controller),
    "AmbCompensator": ("compensator.c", _compensator),
}


def twin_model_description(ident: str, machine: Machine, fmi: int = 2) -> bytes:
    """The modelDescription the pythonfmu (``fmi`` 2) or pythonfmu3 (3) build of ``ident`` for
    ``machine`` has (units, dependencies, starts), from a probe instance of its slave class in a
    bundle of the machine."""
    name = f"ambp{'' if fmi == 2 else fmi}_{digest(machine)}_{ident.lower()}"  # never a loaded FMU's bundle
    module, cls, _ = FMUS[ident]
    return probed_model_description(
        ident, module, cls, name, machine_sources(machine), fmi, machine.default_experiment()
    )


def write_native_machine_fmu(ident: str, machine: Machine, path: Path | str, fmi: int = 2) -> Path:
    """Write the native FMI ``fmi`` (2 or 3) FMU ``ident`` (a key of :data:`MODELS`) of ``machine`` at ``path``."""
    model_file, constants = MODELS[ident]
    files = {name: f.read_bytes() for name, f in machine.hashed_files()}
    data = {Path(name).stem: tomllib.loads(b.decode()) for name, b in files.items()}  # role (or "machine") -> dict
    md = twin_model_description(ident, machine, fmi)
    res = {f"ambc_native_{ident.lower()}/machine/{name}": b for name, b in files.items()}
    return write_native_fmu(
        path, ident, md, model_file, constants(data, md), res, f"amb-cosim build --native (machine {machine.name})"
    )
