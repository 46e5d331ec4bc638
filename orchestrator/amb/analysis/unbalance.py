"""``amb-cosim sync`` and ``amb-cosim balance``: post-processing of unbalance run-ups (Sec 4.3-4.4)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ....components.actuator import Actuator, ActuatorParams
from ....components.analysis.synchronous import balancing_matrix, estimate_unbalance, synchronous_amplitudes
from ....components.rotor import RotorModel
from ....models import Machine, MachineError, machine_of
from ...engine.errors import UserError
from ...engine.readback.readback import info, read_signals

CH = ("1x", "2x", "1y", "2y")
#: largest condition number of the influence matrix T accepted: beyond it the planes are not
#: separated by the speeds used (constant speed gives ~1e5 and unbalances of 1e11 g mm)
MAX_CONDITION = 1e4


def _load(mcap: Path, topics=("/rotor", "/controller")):
    s = read_signals(mcap, list(topics))
    rot = next((v for v in s.values() if "beta" in v and "y_1x" in v), None)
    if rot is None:
        raise UserError(f"{mcap}: needs the rotor's beta and y_* logged")
    return s, rot


def sync_table(mcap: Path, window: float = 0.1) -> dict:
    """Synchronous amplitudes of sensor displacements [m] and control currents [A] versus speed."""
    s, rot = _load(mcap)
    sig = {f"y_{c}": rot[f"y_{c}"] for c in CH}
    ctl = next((v for v in s.values() if "i_ref_1x" in v), None)
    if ctl is not None and len(ctl["t"]) == len(rot["t"]):
        sig.update({f"i_ref_{c}": ctl[f"i_ref_{c}"] for c in CH})
    tc, speed, ph = synchronous_amplitudes(rot["t"], rot["beta"], sig, window)
    return {"t": tc, "speed_hz": speed, "amplitude": {k: np.abs(v) for k, v in ph.items()}}


def write_sync(mcaps: list[Path], png: Path, csv_path: Path | None) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    rows = []
    for m in mcaps:
        d = sync_table(m)
        for k, ls in (("2x", "-"), ("1x", "--")):
            a1.plot(d["speed_hz"], d["amplitude"][f"y_{k}"] * 1e6, ls, label=f"{m.stem} y_{k}")
            if f"i_ref_{k}" in d["amplitude"]:
                a2.plot(d["speed_hz"], d["amplitude"][f"i_ref_{k}"], ls, label=f"{m.stem} i_ref_{k}")
        for i in range(len(d["t"])):
            rows.append(
                [m.name, f"{d['t'][i]:.4f}", f"{d['speed_hz'][i]:.3f}"]
                + [
                    f"{d['amplitude'].get(k, [np.nan] * len(d['t']))[i]:.6g}"
                    for k in [f"y_{c}" for c in CH] + [f"i_ref_{c}" for c in CH]
                ]
            )
    a1.set(ylabel="synchronous displacement [um]", title="synchronous amplitudes versus speed (Fig 44)")
    a2.set(xlabel="speed [Hz]", ylabel="synchronous control current [A]", yscale="log")
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=7)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    files = [png]
    if csv_path:
        with open(csv_path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["file", "t_s", "speed_hz"] + [f"y_{c}_m" for c in CH] + [f"i_ref_{c}_A" for c in CH])
            w.writerows(rows)
        files.append(csv_path)
    return files


def recorded_machine(mcap: Path) -> Machine:
    """The machine folder of the system a recording was made of (its ``run`` metadata)."""
    system = info(mcap)["metadata"].get("run", {}).get("system")
    try:
        m = machine_of(system) if system else None
    except MachineError as e:
        raise UserError(f"{mcap}: {e}; give the machine folder with --machine") from None
    if m is None:
        raise UserError(
            f"{mcap}: the recorded system {system or '(not recorded)'} is not in a machine folder; "
            f"give the machine folder with --machine"
        )
    return m


def _forward(ph: dict, name: str) -> np.ndarray:
    """(windows, 2): the forward component in the rotating frame per end, (P_x + j P_y) / 2, of the
    phasors ``<name>_1x`` .. ``<name>_2y``."""
    return np.column_stack(
        [(ph[f"{name}_1x"] + 1j * ph[f"{name}_1y"]) / 2, (ph[f"{name}_2x"] + 1j * ph[f"{name}_2y"]) / 2]
    )


def balance(
    mcaps: Path | list[Path],
    machine: Machine,
    f_from: float | None = None,
    f_to: float | None = None,
    noise: float = 0.0,
    modes: int | None = None,
    seed: int = 1,
    position_stiffness: float | None = None,
    skip: float = 0.0,
) -> dict:
    """Balancing-plane unbalances [kg m] from compensated runs (Eq 47-50): one run-up, or several
    runs (e.g. at constant speeds) whose windows are pooled.

    The speed band defaults to the machine's ``[balance]`` table, the modes to its ``modes`` or
    else all of the rotor model's (a T with fewer modes than the simulated rotor leaves out the
    higher modes' response: a biased estimate), the position and current stiffness to the
    zero-load linearization of its actuator. ``skip`` [s]: the first seconds of each recording
    are left out (a compensator still converging). Where the controller's ``i_ref_*`` are logged,
    the synchronous controlled force the compensation has not yet removed (h_f k_cf / (L_dyn jW +
    k_cf) times the synchronous reference, Eq 3) is accounted for.
    """
    mcaps = [mcaps] if isinstance(mcaps, (str, Path)) else list(mcaps)
    b = machine.section("balance")
    f_from = b.get("from", 0.0) if f_from is None else f_from
    f_to = b.get("to", float("inf")) if f_to is None else f_to
    model = RotorModel.from_dict(machine.load("rotor"))
    modes = b.get("modes", model.n) if modes is None else modes
    if not 1 <= modes <= model.n:
        raise UserError(f"--modes must be between 1 and the rotor's {model.n} modes, got {modes}")
    act = ActuatorParams.from_dict(machine.load("actuator"))
    h_f, c = Actuator(act).linearization()
    position_stiffness = c if position_stiffness is None else position_stiffness
    rng = np.random.default_rng(seed)
    speeds, p_rot, forces = [], [], []
    corrected = True
    for mcap in mcaps:
        s, rot = _load(Path(mcap))
        sig = {f"y_{c}": rot[f"y_{c}"] + (rng.normal(0.0, noise, rot["t"].size) if noise else 0.0) for c in CH}
        ctl = next((v for v in s.values() if "i_ref_1x" in v), None)
        has_current = ctl is not None and len(ctl["t"]) == len(rot["t"])
        corrected &= has_current
        if has_current:
            sig.update({f"i_ref_{c}": ctl[f"i_ref_{c}"] for c in CH})
        tc, speed, ph = synchronous_amplitudes(rot["t"], rot["beta"], sig, 0.1)
        # the band's edges with a relative 1e-6: a run at constant speed on an edge stays in
        m = (speed >= f_from * (1 - 1e-6)) & (speed <= f_to * (1 + 1e-6)) & (tc - rot["t"][0] >= skip)
        speeds.append(speed[m])
        p_rot.append(_forward(ph, "y")[m])
        if has_current:
            i_rot = _forward(ph, "i_ref")[m]
            jw = 2j * np.pi * speed[m][:, None]
            forces.append(h_f * act.k_cf / (act.L * jw + act.k_cf) * i_rot)
    speed, p_rot = np.concatenate(speeds), np.vstack(p_rot)
    names = ", ".join(Path(x).name for x in mcaps)
    if speed.size < 3:
        raise UserError(f"{names}: fewer than 3 windows between {f_from} and {f_to} Hz (after {skip} s)")
    cond = np.linalg.cond(balancing_matrix(model, speed, modes, position_stiffness))
    if not cond < MAX_CONDITION:
        raise UserError(
            f"{names}: the {speed.size} windows used ({speed.min():.1f}-{speed.max():.1f} Hz) do not "
            f"separate {model.B_bal.shape[1]} balancing planes with {modes} modes (condition number of T "
            f"{cond:.3g}); balance needs a run-up over a speed band or runs at several speeds, or fewer modes"
        )
    U = estimate_unbalance(
        model, speed, p_rot, modes, position_stiffness, forces=np.vstack(forces) if corrected else None
    )
    return {
        "planes": [
            {
                "plane": k + 1,
                "unbalance_gmm": abs(u) * 1e6,
                "phase_deg": float(np.degrees(np.angle(u))),
                "correction_gmm": abs(u) * 1e6,
                "correction_phase_deg": float(np.degrees(np.angle(-u))),
            }
            for k, u in enumerate(U)
        ],
        "U_bp": U,
        "speeds": int(speed.size),
        "position_stiffness": position_stiffness,
        "current_stiffness": h_f,
        "force_corrected": bool(corrected),
        "from_hz": f_from,
        "to_hz": f_to,
        "modes": modes,
        "recordings": len(mcaps),
    }
