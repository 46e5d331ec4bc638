"""``amb-cosim rotor-fem``: a shaft file (TOML, :mod:`...components.fem.shaft`) to the rotor data of
a machine folder, with the figures an engineer checks first.

Writes ``MACHINE_DIR/rotor.toml`` (the modal model of :mod:`...components.fem.model`: the two rigid
modes and the first N bending modes of the free-free rotor at rest, with ``residual`` two residual
modes of the bearing forces), and with ``like`` a whole
machine folder: the other data files, systems and run files of that machine, and a machine.toml
naming the new rotor (where the folder has none yet). Figures: mass, centre of mass, polar and
transverse inertia; the free-free frequencies at rest and at a speed (forward / backward); the
unsupported critical speeds of the full FEM and of the reduced model (Eq 11); the shaft drawing
with its stations and the first mode shapes, and the Campbell diagram (PNG).
"""

from __future__ import annotations

import math
import shutil
import tomllib
from pathlib import Path

import numpy as np

from ....components.fem.model import HZ, ModalRotor, RotorFem, whirl_modes
from ....components.fem.shaft import Shaft, shaft_from_dict
from ....components.rotor import RotorModel
from ....models import MANIFEST, machine
from ...engine.config.runfile import read_toml
from ...engine.errors import UserError
from ...engine.work_limits import SHAFT_ELEMENTS
from .shaft_schema import check_shaft

#: free-free modes of the basis the whirl frequencies are computed in (rigid + bending)
WHIRL_BASIS = 40


def whirl_table(fem: RotorFem, modal: ModalRotor, omega: float) -> list[dict]:
    """The free-free whirl modes at ``omega`` [rad/s] of the FEM projected onto its lowest
    :data:`WHIRL_BASIS` free-free modes at rest (all of them for a smaller FEM; the gyroscopic
    coupling of a rotor's low modes with modes above that is negligible: tested against the full
    FEM), each labelled by the retained mode it projects on most: [{mode, forward_Hz,
    backward_Hz}]; a rigid mode's zero frequency is its backward whirl (and, at rest or for the
    translation, its forward one too)."""
    Phi = fem.modal_basis(min(fem.dofs - 2, WHIRL_BASIS - 2))
    M, K, G = (Phi.T @ X @ Phi for X in (fem.M, fem.K, fem.G))
    w, V = whirl_modes(M, K, G, omega, vectors=True)
    m = len(modal.names)
    weight = np.abs(V[:m]) * np.sqrt(np.diag(M)[:m])[:, None]  # the retained modes are the basis' first m
    zero = 1e-6 * max(1.0, float(np.max(np.abs(w))))
    out = {name: {"mode": name, "forward_Hz": None, "backward_Hz": None} for name in modal.names}
    for k in np.argsort(np.abs(w)):
        row = out[modal.names[int(np.argmax(weight[:, k]))]]
        if abs(w[k]) < zero:  # a rigid mode's zero: its backward whirl, then its forward one
            key = "backward_Hz" if row["backward_Hz"] is None else "forward_Hz"
            if row[key] is None:
                row[key] = 0.0
        else:
            key = "forward_Hz" if w[k] > 0 else "backward_Hz"
            if row[key] is None:
                row[key] = float(w[k])
    return [row for row in out.values() if not row["mode"].startswith("residual")]  # residual modes are no modes


def _array(name: str, a: np.ndarray) -> str:
    a = np.asarray(a, float)
    if a.ndim == 1:
        return f"{name} = [" + ", ".join(f"{x:.9g}" for x in a) + "]\n"
    rows = "".join("  [" + ", ".join(f"{x:.9g}" for x in r) + "],\n" for r in a)
    return f"{name} = [\n{rows}]\n"


def rotor_toml(modal: ModalRotor, source: Path, fem_figures: dict, retainer: dict) -> str:
    """The text of a rotor.toml with its provenance."""
    head = (
        f"# Rotor of this machine from the shaft file {source.name} by `amb-cosim rotor-fem` (Timoshenko beam\n"
        f"# FEM, {fem_figures['elements']} elements; free-free modal reduction at rest, Lantto 1999 Sec 2.3):\n"
        f"# modes {', '.join(modal.names)}; mass {fem_figures['mass_kg']:.6g} kg, centre of mass at "
        f"{fem_figures['centre_of_mass_m']:.6g} m from the 1-end.\n"
        "# Rigid modes: unit translation and unit rotation about the centre of mass; bending modes scaled to\n"
        "# a largest nodal displacement of 1, positive at the 1-end"
        + (
            "; residual modes: the bearing forces' response of the\n# truncated modes (modal truncation augmentation)"
            if any(n.startswith("residual") for n in modal.names)
            else ""
        )
        + ". Regenerate with rotor-fem, do not edit.\n"
    )
    body = (
        f'name = "{source.stem} (rotor-fem)"\nmodes = {modal.names!r}\n'.replace("'", '"')
        + f"stations_bearing = {modal.bearings!r}\n".replace("'", '"')
        + f"stations_sensor = {modal.sensors!r}\n".replace("'", '"')
        + f"planes_balancing = {modal.planes!r}\n".replace("'", '"')
        + _array("M", modal.M)
        + _array("K", modal.K)
        + _array("D", modal.D)
        + _array("G", modal.G)
        + _array("B_b", modal.B_b)
        + (
            _array("B_bal", modal.B_bal)
            if modal.B_bal.size
            else "B_bal = [" + ", ".join("[]" for _ in modal.names) + "]\n"
        )
        + _array("C_S", modal.C_S)
        + _array("gravity_modal_mass", modal.gravity_modal_mass)
    )
    for k, v in retainer.items():
        body += f"retainer_{k} = {v!r}\n"
    return head + body


def _referenced(run_file: Path) -> list[str]:
    """The files inside its folder that a run file names (``system``, ``[swap]``, ``[[inputs]]``
    tables), relative to the folder; nothing for a TOML file that is no run file."""
    doc = tomllib.loads(run_file.read_text())
    if "system" not in doc:
        return []
    names = [doc["system"], *doc.get("swap", {}).values(), *(i.get("file", "") for i in doc.get("inputs", []))]
    folder = run_file.parent.resolve()
    found = []
    for n in names:
        p = (folder / str(n)).resolve()
        if n and p.is_file() and p.is_relative_to(folder):
            found.append(p.relative_to(folder).as_posix())
    return found


def _new_machine(out: Path, like: Path, rotor_file: str) -> list[str]:
    """Copy ``like``'s data files (all but the rotor), systems, run files and the sweep and tune
    files of its subfolders into ``out`` and write
    a machine.toml naming ``rotor_file``; returns the files written."""
    src = machine(like)
    written = []
    for role, f in src.files.items():
        if role != "rotor":
            shutil.copy2(f, out / f.name)
            written.append(f.name)
    for f in sorted(
        list(src.folder.glob("*.ssd"))
        + [p for p in src.folder.glob("*.toml") if p.name != MANIFEST and p not in src.files.values()]
    ):
        shutil.copy2(f, out / f.name)
        written.append(f.name)
    for f in sorted(src.folder.glob("*/*.toml")):  # sweep and tune files (their runs are copied above)
        (out / f.parent.name).mkdir(exist_ok=True)
        shutil.copy2(f, out / f.parent.name / f.name)
        written.append(f"{f.parent.name}/{f.name}")
    for rel in sorted({r for f in src.folder.glob("*.toml") for r in _referenced(f)} - set(written)):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src.folder / rel, out / rel)
        written.append(rel)
    text = (src.folder / MANIFEST).read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("name = "):
            line = f'name = "{out.name}"'
        elif line.startswith("description = "):
            line = f'description = "{out.name}: rotor from rotor-fem, the rest of machine {src.name}"'
        elif line.split("=")[0].strip() == "rotor" and "=" in line:
            line = f'rotor = "{rotor_file}"'
        lines.append(line)
    (out / MANIFEST).write_text(
        f"# Made by `amb-cosim rotor-fem --like {src.folder}`: the rotor from the shaft file, "
        f"everything else copied from {src.name}.\n" + "\n".join(lines) + "\n"
    )
    return [MANIFEST] + written


def read_shaft(shaft_file: Path, max_elements: int = SHAFT_ELEMENTS) -> Shaft:
    """The checked shaft of ``shaft_file`` (at most ``max_elements`` elements); one
    :class:`UserError` line for anything wrong with it."""
    doc = read_toml(shaft_file, "shaft")
    check_shaft(doc, str(shaft_file))
    elements = sum(s.get("n", 1) for s in doc["section"])
    if elements > max_elements:
        raise UserError(
            f"{shaft_file}: {elements:,} elements asked for, more than {max_elements:,} "
            "(--max-elements N allows more; the eigenproblem grows with their cube)"
        )
    try:
        return shaft_from_dict(doc, str(shaft_file))
    except ValueError as e:
        raise UserError(str(e)) from None


def rotor_fem(
    shaft_file: Path | str,
    out: Path | str,
    bending: int = 2,
    like: Path | str | None = None,
    speed_hz: float | None = None,
    residual: bool = False,
    max_elements: int = SHAFT_ELEMENTS,
) -> dict:
    """Build the FEM of ``shaft_file`` (at most ``max_elements`` elements), write the rotor data
    into ``out`` (and the machine with ``like``), draw the pictures; returns the figures."""
    shaft_file, out = Path(shaft_file), Path(out)
    sh = read_shaft(shaft_file, max_elements)
    if bending < 1:
        raise UserError(f"--modes must be at least 1 bending mode, got {bending}")
    if speed_hz is not None and not (math.isfinite(speed_hz) and speed_hz >= 0):
        raise UserError(f"--speed must be a finite speed >= 0 Hz, got {speed_hz!r}")
    fem = RotorFem.assemble(sh)
    try:
        modal = fem.reduce(bending, residual=residual)
    except ValueError as e:
        raise UserError(f"{shaft_file}: {e}") from None
    out.mkdir(parents=True, exist_ok=True)
    retainer = dict(sh.retainer)
    template = machine(like) if like is not None else None
    if template is not None and not retainer:
        rd = template.load("rotor")
        retainer = {k: rd[f"retainer_{k}"] for k in ("clearance", "radius") if f"retainer_{k}" in rd}
    if speed_hz is None and template is not None:
        speed_hz = template.section("analysis").get("max_speed")
    figures = {
        "shaft": str(shaft_file),
        "elements": len(sh.elements),
        "nodes": len(sh.nodes),
        "length_m": float(sh.nodes[-1]),
        "mass_kg": sh.mass(),
        "centre_of_mass_m": sh.centre_of_mass(),
        "polar_inertia_kgm2": sh.polar_inertia(),
        "transverse_inertia_kgm2": sh.transverse_inertia(),
    }
    f_rest, _ = fem.bending_modes(bending)
    figures["bending_Hz"] = f_rest.tolist()
    figures["modes"] = modal.names
    figures["modal_frequencies_Hz"] = (np.sqrt(modal.K / modal.M) / HZ).tolist()
    figures["modal_mass"] = modal.M.tolist()
    figures["off_diagonal"] = modal.off_diagonal
    figures["critical_speeds_fem_Hz"] = fem.critical_speeds(bending).tolist()
    figures["backward_critical_speeds_fem_Hz"] = fem.critical_speeds(bending, backward=True).tolist()
    reduced = RotorModel.from_dict(modal.rotor_data())
    figures["critical_speeds_reduced_Hz"] = reduced.unsupported_critical_speeds().tolist()
    figures["speed_Hz"] = float(speed_hz) if speed_hz else None
    if speed_hz:
        figures["whirl"] = whirl_table(fem, modal, HZ * float(speed_hz))
    rotor_file = "rotor.toml"
    if (out / MANIFEST).exists():  # an existing machine: the rotor file it names
        rotor_file = str(read_toml(out / MANIFEST, "machine").get("data", {}).get("rotor", rotor_file))
    (out / rotor_file).write_text(rotor_toml(modal, shaft_file, figures, retainer))
    figures["rotor"] = str(out / rotor_file)
    figures["machine_files"] = []
    if template is not None and not (out / MANIFEST).exists():  # an existing machine keeps its own files
        figures["machine_files"] = _new_machine(out, template.folder, rotor_file)
    from .rotor_fem_plots import campbell_picture, shaft_picture

    top = max(float(speed_hz or 0.0), 1.2 * figures["critical_speeds_fem_Hz"][0])
    figures["pictures"] = [
        str(shaft_picture(fem, modal, out / "rotor_shaft.png")),
        str(
            campbell_picture(
                lambda w: whirl_table(fem, modal, w),
                modal,
                top,
                out / "rotor_campbell.png",
                figures["critical_speeds_fem_Hz"],
            )
        ),
    ]
    return figures


def format_figures(fig: dict) -> str:
    """The screen summary of :func:`rotor_fem`."""
    lines = [
        f"shaft            {fig['shaft']}: {fig['elements']} elements, {fig['length_m']:.4g} m",
        f"mass             {fig['mass_kg']:.6g} kg, centre of mass {fig['centre_of_mass_m']:.6g} m from the 1-end",
        (
            f"inertia          polar {fig['polar_inertia_kgm2']:.6g} kg m2, transverse (about the centre of mass) "
            f"{fig['transverse_inertia_kgm2']:.6g} kg m2"
        ),
        "free-free, rest  rigid 0, 0 Hz; bending " + ", ".join(f"{f:.1f}" for f in fig["bending_Hz"]) + " Hz",
        "modal masses     "
        + ", ".join(f"{m:.4g}" for m in fig["modal_mass"])
        + " (translation, conical [kg m2], bending)",
    ]
    if len(fig["modes"]) > 2 + len(fig["bending_Hz"]):
        lines.append(
            "residual modes   "
            + ", ".join(f"{f:.1f}" for f in fig["modal_frequencies_Hz"][2 + len(fig["bending_Hz"]) :])
            + " Hz (modal truncation augmentation for the bearing forces)"
        )
    if fig.get("whirl"):
        parts = []
        for w in fig["whirl"]:
            fw = "-" if w["forward_Hz"] is None else f"{w['forward_Hz']:.1f}"
            bw = "-" if w["backward_Hz"] is None else f"{-w['backward_Hz']:.1f}"
            parts.append(f"{w['mode']} {fw} / {bw}")
        lines.append(f"at {fig['speed_Hz']:g} Hz        forward / backward [Hz]: " + "; ".join(parts))
    lines.append(
        "critical (Eq 11) full FEM "
        + ", ".join(f"{f:.1f}" for f in fig["critical_speeds_fem_Hz"])
        + " Hz; reduced model "
        + ", ".join(f"{f:.1f}" for f in fig["critical_speeds_reduced_Hz"])
        + " Hz"
    )
    lines.append(
        "backward critical full FEM "
        + ", ".join(f"{f:.1f}" for f in fig["backward_critical_speeds_fem_Hz"])
        + " Hz (a backward whirl at the speed)"
    )
    lines.append(f"rotor data       {fig['rotor']}")
    if fig["machine_files"]:
        lines.append("machine          " + ", ".join(fig["machine_files"]))
    lines.append("figures          " + ", ".join(fig["pictures"]))
    return "\n".join(lines)
