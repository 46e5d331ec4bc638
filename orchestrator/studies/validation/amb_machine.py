"""Our values for an AMB machine's document: the loop analysis, the actuator, the rotor, the
worst-frequency H-infinity designs and the saturation thresholds, each computed by the code path
of the command that reports it (``analyze``, ``describe``, ``rotor-fem``'s rotor model, ``benchmark
lantto-hinf``, ``run``).

Quantity sets (``[document] sets`` of literature.toml) and the keys each gives:

* ``loop`` (the run file ``[document] run``, as ``analyze`` reads it): ``gain_drop``,
  ``gain_increase`` (read off the numerical ranges as Lantto 1999 Sec 3.4 reads them, with the
  10 % sensor error; notes carry the state-space limits), ``rotation_angles_deg`` (Eq 29),
  ``reduced_masses_kg``, ``reduced_stiffnesses_n_per_m``, ``reduced_bending_gains`` (Eq 33),
  ``bending_damping`` (the least damped closed-loop bending mode), ``bending_peak_hz`` (where the
  position responds most to a force at the controller output: S at the output, Sec 3.4's sweep),
  ``unsupported_critical_speed_hz`` (Eq 11), ``bending_frequency_hz`` (free-free, at rest),
  ``backward_critical_speed_hz`` (the backward bending whirl of the free rotor equal to the speed),
  ``siso_crossing`` (Eq 18 on the Sec 3.2 point mass, Fig 16), ``modal_force_n`` and
  ``allowed_modal_unbalance_gmm`` (Fig 11: the bearing force that holds a modal unbalance at the
  critical speed through the mode's bearing gains b31, b32), ``bending_bearing_gains``,
  ``point_mass`` (Sec 3.2's m_r, c_r: the reduced model at alpha1 = alpha2 = 0),
  ``compensation_share_<i>`` (Sec 4.3, Fig 41: the share of the i-th speed band of the text's
  schedule over which the compensator's i-th k_unb is robustly stable, Eq 43 with phi(K_in)),
  ``compensation_pays_from_hz`` (the lowest speed with sigma_min(I + L) < 1);
* ``actuator``: ``force_bandwidth_hz`` (Eq 4), ``load_capacity_axis_n`` (one magnet at i_max),
  ``load_capacity_between_n`` (the two magnets either side of the direction between them, each at
  i_max, at 45 deg), ``current_stiffness_zero_load``, ``position_stiffness_zero_load``
  (linearization at zero load), ``limit_cycle_gain_75v`` (Fig 32, the ranges with the document's
  sensor error, searched as ``describe`` does);
* ``hinf`` (hinf.toml): per design ``hinf_gamma``, ``hinf_lowpass_hz``, ``hinf_lowpass_zeta``,
  ``hinf_kp``, ``hinf_kd``, the all-pass pair of Eq 21, ``hinf_phase_margin_deg``;
* ``saturation`` (full report only: two co-simulations): ``fig35_thresholds``;
* ``balancing`` (Sec 4.4, Eq 51-52): ``eq51_position_stiffness``, ``eq52_bending_stiffness``,
  ``eq52_sensor_<case>`` (the 3 x 3 matrices mapping true to estimated modal unbalances),
  ``force_error_gmm`` (the estimate's error per rotating force on a balancing plane),
  ``unbalance_for_vibration_gmm`` (the modal unbalance giving a vibration at a sensor and speed),
  ``noise_error_gmm`` (standard deviation of the estimates for a sensor noise).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from ....components.actuator import Actuator, ActuatorParams
from ....components.analysis.compensation import compensation_margin, intervals
from ....components.analysis.margins import gain_range, sensitivity_peak, sensor_vertices
from ....components.analysis.numerical_range import is_symmetric_loop, support, symmetric_hull
from ....components.analysis.nyquist import densify, uncertainty_region
from ....components.analysis.reduced import reduced_models, rotation_angles
from ....components.analysis.structured import structured_support
from ....components.controllers.position import ControllerDesign
from ....models import machine
from ...amb.analysis.analyze import loop_from_run
from ...engine.config.runfile import read_run
from .rows import Literature

HZ = 2 * np.pi
DIRECTIONS = 180


def range_gain_limits(loop, omega: float, w: np.ndarray, sensor_error: float) -> tuple[float, float, float]:
    """(gain drop, gain increase, frequency [Hz] of the increase limit) read off the numerical
    ranges (Lantto 1999 Sec 3.3-3.4): the common gain factors k at which -1 enters k W(L(jw)).

    W is the hull of the ranges over the sensor-error vertices (unstructured, Eq 24), replaced by
    the structured ranges (Appendix A) wherever that meets the negative real axis. -r (r > 0)
    lies in a convex set of support h(alpha) iff -r cos(alpha) <= h(alpha) for every alpha, so the
    set meets the negative real axis in [-r_hi, -r_lo] and the gains 1/r_hi .. 1/r_lo put -1 in it.
    """
    verts = np.stack([loop.open_loop(omega, w, "input", K_out=K) for K in sensor_vertices(sensor_error)])
    h = symmetric_hull(verts, DIRECTIONS)[0] if is_symmetric_loop(verts) else support(verts, DIRECTIONS).max(axis=0)
    alpha = 2 * np.pi * np.arange(DIRECTIONS) / DIRECTIONS
    c = np.cos(alpha)
    pos, neg = c > 1e-9, c < -1e-9

    def limits(H):
        r_lo = np.maximum(np.max(-H[:, pos] / c[pos], axis=1), 0.0)
        r_hi = np.min(H[:, neg] / -c[neg], axis=1)
        return r_lo, r_hi

    r_lo, r_hi = limits(h)
    k = np.where(r_lo <= r_hi)[0]
    if k.size:
        r_lo[k], r_hi[k] = limits(structured_support(verts[:, k], DIRECTIONS))
    meets = r_lo <= r_hi
    drop = [1 / r_lo[i] for i in np.where(meets & (r_lo > 1.0))[0]]
    up = [(1 / r_hi[i], w[i] / HZ) for i in np.where(meets & (r_hi < 1.0) & (r_hi > 0))[0]]
    k_up, f_up = min(up) if up else (math.inf, math.nan)
    return (max(drop) if drop else 0.0), k_up, f_up


def _bending_mode(loop, omega: float, near_hz: float) -> tuple[float, float]:
    p = loop.poles(omega)
    p = p[p.imag > 0]
    k = int(np.argmin(np.abs(p.imag / HZ - near_hz)))
    return float(p[k].imag / HZ), float(-p[k].real / abs(p[k]))


def loop_set(lit: Literature) -> dict:
    s = lit.settings
    loop, _, desc = loop_from_run(lit.folder / s["run"])
    out: dict = {}
    w = HZ * np.geomspace(1.0, 2000.0, 4000)
    a1, a2 = rotation_angles(loop.rotor)
    out["rotation_angles_deg"] = (a1, a2)
    red = reduced_models(loop.rotor, loop.actuator.c0, -45.0, 45.0)
    out["reduced_masses_kg"] = tuple(red.m_r)
    out["reduced_stiffnesses_n_per_m"] = tuple(red.c_r)
    out["reduced_bending_gains"] = (float(red.v[0, 2]), float(red.v[1, 2]))
    f_b, z_b = _bending_mode(loop, 0.0, s["bending_near_hz"])  # (f_b: the mode's closed-loop frequency)
    h_f0, _ = Actuator(loop.actuator).linearization()  # the zero-load current stiffness
    at_h0 = dataclasses.replace(loop, actuator=dataclasses.replace(loop.actuator, h_f0=h_f0))
    _, z_h0 = _bending_mode(at_h0, 0.0, s["bending_near_hz"])
    at_op, _, _ = loop_from_run(lit.folder / s["run"], at="operating-point")
    _, z_op = _bending_mode(at_op, 0.0, s["bending_near_hz"])
    out["bending_damping"] = (
        z_b,
        f"closed loop at {f_b:.1f} Hz; {z_h0:.4f} with h_f = {h_f0:.1f} N/A, {z_op:.4f} at the run's operating "
        "point with the motion voltage",
    )
    band = desc["settings"].bending_band
    w_rigid = w[w < HZ * band[0]] if band else w  # Fig 29's frequencies: below the bending modes
    drop, up, f_up = range_gain_limits(loop, 0.0, w_rigid, s["sensor_error"])
    _, up_all, f_all = range_gain_limits(loop, 0.0, w, s["sensor_error"])
    lo, hi = gain_range(loop, 0.0)
    lo_e, hi_e = gain_range(loop, 0.0, sensor_error=s["sensor_error"])
    out["gain_drop"] = (drop, f"numerical ranges; state space {lo_e:.3f} (nominal sensors {lo:.3f})")
    out["gain_increase"] = (
        up,
        f"numerical ranges below {band[0] if band else 0:g} Hz, at {f_up:.0f} Hz; with the bending modes "
        f"{up_all:.3f} at {f_all:.0f} Hz; state space {hi_e:.3f} (nominal sensors {hi:.3f}, "
        f"{gain_range(at_h0, 0.0)[1]:.3f} with h_f = {h_f0:.1f} N/A)",
    )
    out.update(_robustness(loop, desc["settings"], s, f_b))
    _, f_pk = sensitivity_peak(loop, 0.0, HZ * np.geomspace(400.0, 900.0, 800), "output", 1.0)
    out["bending_peak_hz"] = f_pk
    rot = loop.rotor
    out["unsupported_critical_speed_hz"] = float(rot.unsupported_critical_speeds()[0])
    out["bending_frequency_hz"] = float(rot.free_free_frequencies(0.0).min())
    out["backward_critical_speed_hz"] = _backward_critical(rot, s["bending_near_hz"])
    out["siso_crossing"] = _siso_crossing(lit, loop)
    b3 = (float(rot.B_b[2][0]), float(rot.B_b[2][1]))
    out["bending_bearing_gains"] = b3
    u = s["modal_unbalance_kgm"]
    w_c = HZ * out["unsupported_critical_speed_hz"]
    out["modal_force_n"] = (u * w_c**2 / sum(b3), "per bearing, both bearings pushing alike")
    out["allowed_modal_unbalance_gmm"] = s["available_force_n"] * sum(b3) / w_c**2 * 1e6
    red0 = reduced_models(loop.rotor, loop.actuator.c0, 0.0, 0.0)
    out["point_mass"] = (
        (float(red0.m_r[1]), float(red0.c_r[1])),
        f"the 2-end of the reduced models at alpha1 = alpha2 = 0; the 1-end {red0.m_r[0]:.1f} kg",
    )
    out.update(_compensation(lit, loop))
    return out


#: compensation_margins by the digest of what they are computed from (a report's rows and its
#: figure take the same margins of the same run's loop)
_MARGINS: dict[str, tuple] = {}


def compensation_margins(lit: Literature, loop) -> tuple[np.ndarray, list[tuple[tuple[float, float], str, np.ndarray]]]:
    """Sec 4.3 / Fig 41 on the loop at each speed of the settings' grid [Hz] (its rotation
    frequency, the document's sensor error): per band of the text's schedule (``bands_hz``) and the
    machine's k_unb for it (compensator.toml's bands, in order), the robust-stability margin of
    Eq 43 with the uncertainty region phi(K_in) of Fig A4 (positive: converges robustly).
    Returns (speeds, [(band, "k_unb 0.2 e^-j90", margin per speed)]). ``loop`` is the loop of the
    settings' run (``loop_from_run``); a second call on the same machine data returns the first's."""
    h = hashlib.sha256(json.dumps(lit.settings, sort_keys=True, default=str).encode())
    for _, f in [*machine(lit.folder).hashed_files(), ("run", lit.folder / lit.settings["run"])]:
        h.update(f.read_bytes())
    key = h.hexdigest()
    if key not in _MARGINS:
        _MARGINS[key] = _compensation_margins(lit, loop)
    return _MARGINS[key]


def _compensation_margins(lit: Literature, loop) -> tuple:
    s = lit.settings["compensation"]
    f = np.arange(s["from_hz"], s["to_hz"] + 0.5, s["step_hz"])
    verts = sensor_vertices(lit.settings["sensor_error"])
    L = np.stack(
        [np.stack([loop.open_loop(HZ * x, np.array([HZ * x]), "input", K_out=K)[0] for x in f]) for K in verts]
    )
    region = densify(uncertainty_region())
    out = []
    for band, b in zip(s["bands_hz"], machine(lit.folder).load("compensator")["bands"]):
        k = b["k_abs"] * np.exp(1j * np.radians(b["k_deg"]))
        phase = f" e^{'-' if b['k_deg'] < 0 else ''}j{abs(b['k_deg']):g}" if b["k_deg"] else ""
        out.append((tuple(band), f"k_unb {b['k_abs']:g}{phase}", compensation_margin(L, k, region)))
    return f, out


def _compensation(lit: Literature, loop) -> dict:
    """The share of each band of the text's schedule over which its k_unb converges robustly
    (:func:`compensation_margins`), and the lowest speed at which the ranges of the open loop at the
    sensors enter the unit circle about -1 (sigma_min(I + L) < 1: compensation starts to pay)."""
    f, bands = compensation_margins(lit, loop)
    out: dict = {}
    for i, ((lo, hi), label, margin) in enumerate(bands, start=1):
        ok = margin > 0
        inside = (f >= lo) & (f <= hi)
        robust = ", ".join(f"{a:.0f}-{z:.0f}" for a, z in intervals(f, ok)) or "nowhere"
        out[f"compensation_share_{i}"] = (float(ok[inside].mean()), f"{label} robust over {robust} Hz")

    def pays(lp) -> np.ndarray:  # the speeds with sigma_min(I + L_out(j Omega)) < 1
        L_out = np.stack([lp.open_loop(HZ * x, np.array([HZ * x]), "output")[0] for x in f])
        return f[np.linalg.svd(np.eye(4) + L_out, compute_uv=False)[:, -1] < 1.0]

    a = loop.actuator
    pays_nominal = pays(loop)
    pays_zero = pays(dataclasses.replace(loop, actuator=dataclasses.replace(a, h_f0=a.h_f00, c0=a.c00)))
    out["compensation_pays_from_hz"] = (
        float(pays_nominal.min()) if pays_nominal.size else math.nan,
        f"{pays_zero.min():.0f} Hz with the zero-load h_f00, c00 of Sec 4.2" if pays_zero.size else "",
    )
    return out


def _robustness(loop, settings, s: dict, f_bend: float) -> dict:
    """The generalized Nyquist verdict of ``analyze`` (frequencies where the structured numerical
    ranges touch the forbidden region), at rest, as the data give it and with the first bending
    mode's modal damping raised until its closed-loop damping is the text's (``bending_damping_text``)."""
    from ...amb.analysis.analyze import analyze

    def hits(lp) -> int:
        return len(
            analyze(lp, [0.0], sensor_error=s["sensor_error"], settings=settings)["speeds"]["0"]["structured_hits_hz"]
        )

    def with_factor(x: float):
        D = np.array(loop.rotor.D, float)
        D[2] *= x
        return dataclasses.replace(loop, rotor=dataclasses.replace(loop.rotor, D=D))

    lo, hi = 1.0, 10.0  # bisection on the modal damping factor (the closed-loop damping grows with it)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _bending_mode(with_factor(mid), 0.0, f_bend)[1] < s["bending_damping_text"] else (lo, mid)
    return {
        "gnd_structured_hits": (hits(loop), "frequencies of the 2000-point grid, at rest"),
        "gnd_structured_hits_text_damping": (
            hits(with_factor(hi)),
            f"modal damping of the first bending mode x{hi:.2f}: closed-loop damping {s['bending_damping_text']}",
        ),
    }


def _backward_critical(rot, near_hz: float) -> float:
    """The speed [Hz] at which the backward first-bending whirl of the free rotor equals the speed."""

    def backward(sp: float) -> float:
        f = rot.free_free_frequencies(HZ * sp)
        f = f[f > 0.5 * near_hz]
        return float(f.min())

    lo, hi = 0.5 * near_hz, 1.5 * near_hz
    for _ in range(60):  # bisection on backward(sp) - sp, falling through zero
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if backward(mid) > mid else (lo, mid)
    return 0.5 * (lo + hi)


def _siso_crossing(lit: Literature, loop) -> float:
    """First crossing of the negative real axis of Eq 18's loop on the point mass of Sec 3.2 (Fig 16)."""
    s = lit.settings["siso"]
    d = ControllerDesign.from_dict(s["design"], machine(lit.folder).load("controllers")[s["design"]])
    w = HZ * np.geomspace(0.5, 300.0, 20000)
    lag = 1 / (d.amplifier_lag_tau * 1j * w + 1)
    L = loop.actuator.h_f0 * d.frequency_response(w)[:, 0, 0] * lag / (s["m_r"] * (1j * w) ** 2 - s["c_r"])
    k = np.where((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0))[0][0]
    return float(L.real[k])


def actuator_set(lit: Literature) -> dict:
    from ....components.analysis.large_signal import limit_cycle_search, small_signal_limit
    from ...amb.analysis.describe import SEARCH_AMPS, SEARCH_FREQS

    loop, _, _ = loop_from_run(lit.folder / lit.settings["run"])
    p = loop.actuator
    act = Actuator(p)
    f_axis = act.coil_force(p.i_max, act.s0)[0]
    h_f, c = act.linearization()
    err = lit.settings["sensor_error"]

    def lc(params, sensor_error) -> dict:
        return limit_cycle_search(params, loop, 75.0, SEARCH_FREQS, SEARCH_AMPS * p.i_max, sensor_error)

    thesis, nominal = lc(p, err), lc(p, 0.0)
    const = lc(dataclasses.replace(p, variable_inductance=False), err)["limit_cycle_gain"]
    k_ss = small_signal_limit(loop, 0.0, list(SEARCH_FREQS), sensor_error=err)
    return {
        "force_bandwidth_hz": act.force_bandwidth(),
        "load_capacity_axis_n": f_axis,
        "load_capacity_between_n": (2 * f_axis * math.cos(math.pi / 4), "two magnets at 45 deg"),
        "load_capacity_ratio": math.sqrt(2.0),
        "current_stiffness_zero_load": h_f,
        "position_stiffness_zero_load": c,
        "limit_cycle_gain_75v": (
            thesis["limit_cycle_gain"],
            f"{err:.0%} sensor error as Fig 29, at {thesis['at_frequency_hz']:.0f} Hz, "
            f"{thesis['at_amplitude_a']:.1f} A; over the small-signal limit of the same ranges "
            f"{thesis['limit_cycle_gain'] / k_ss:.2f} (text 1.5 / 2.6 = 0.58); nominal sensors (the co-simulated "
            f"machine) {nominal['limit_cycle_gain']:.2f}; a constant L_dyn0 {const:.2f}",
        ),
    }


def hinf_set(lit: Literature) -> dict:
    import control

    from .. import lantto_hinf

    m = machine(lit.folder)
    d = lantto_hinf.settings(m)
    res = lantto_hinf.designs(d)
    eq17 = [v for k, v in res.items() if k.startswith("p_weight")]
    eq21 = res["Eq 21 (bending)"]["factors"]
    out: dict = {
        "hinf_gamma": tuple(v["gamma"] for v in eq17),
        "hinf_lowpass_hz": tuple(v["factors"]["pole_pairs"][0][0] for v in eq17),
        "hinf_lowpass_zeta": tuple(v["factors"]["pole_pairs"][0][1] for v in eq17),
        "hinf_kp": tuple(v["factors"]["kp"] for v in eq17),
        "hinf_kd": tuple(v["factors"]["kd"] for v in eq17),
        "hinf21_gamma": res["Eq 21 (bending)"]["gamma"],
        "hinf21_lowpass": eq21["pole_pairs"][0],
        "hinf21_gains": (eq21["kp"], eq21["kd"]),
        "hinf21_allpass_zero": eq21["zero_pairs"][0],
        "hinf21_allpass_pole": eq21["pole_pairs"][1],
    }
    pm = d["point_mass"]
    plant = control.tf([d["h_f"]], [pm["m_r"], 0.0, -pm["c_r"]])
    pms = []
    for v in eq17:
        _, phase_margin, *_ = control.stability_margins(plant * v["reduced"])
        pms.append(float(phase_margin))
    out["hinf_phase_margin_deg"] = (
        float(np.median(pms)),
        "the middle of the three Eq 17 designs: " + ", ".join(f"{x:.0f}" for x in pms),
    )
    return out


def saturation_set(lit: Literature) -> dict:
    """Fig 35: the two staircase runs co-simulated, the level at which stability is lost."""
    from ...amb.runtime.threshold import staircase_threshold
    from ..runs import run_case

    s = lit.settings["fig35"]
    found = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in s["runs"]:
            cfg = dataclasses.replace(read_run(lit.folder / name), native=True)  # the C twins: the same run, faster
            _, sig = run_case(cfg, Path(tmp) / "fig35.mcap")
            rot = sig["/rotor"]
            p = {k: v for k, v in rot.items() if k.startswith("p_")}
            found.append(staircase_threshold(rot["t"], p, s["start"], s["dwell"], list(s["levels"])))
    return {"fig35_thresholds": tuple(math.nan if f is None else f for f in found)}


def balancing_set(lit: Literature) -> dict:
    """Lantto (1999) Sec 4.4's error analysis of the balancing estimate (Eq 51-52), on the rotor
    model with the estimate's settings (``[document] balancing``): U^ = (T^H T)^-1 T^H T_true U
    with T the modal influence T_m of the speeds and T_true the same with one error."""
    from ....components.analysis.synchronous import synchronous_influence
    from ....components.rotor import RotorModel

    b = lit.settings["balancing"]
    m = machine(lit.folder)
    rot = RotorModel.from_dict(m.load("rotor"))
    n = b["modes"]
    f = np.linspace(b["from_hz"], b["to_hz"], b["points"])
    T = synchronous_influence(rot, f, n)

    def estimate(T_hat, T_true) -> list[float]:
        return np.linalg.lstsq(T_hat, T_true, rcond=None)[0].real.ravel().tolist()

    c = ActuatorParams.from_dict(m.load("actuator")).c0  # Eq 51: the nominal position stiffness
    k_err = np.ones(n)
    k_err[b["bending_mode"]] = b["bending_stiffness_factor"]
    out: dict = {
        "eq51_position_stiffness": estimate(T, synchronous_influence(rot, f, n, position_stiffness=c)),
        "eq52_bending_stiffness": estimate(T, synchronous_influence(rot, f, n, stiffness_factor=k_err)),
    }
    for name, gains in b["sensor_cases"].items():  # the estimate's model with the sensor error
        out[f"eq52_sensor_{name}"] = estimate(synchronous_influence(rot, f, n, sensor_gain=tuple(gains)), T)
    plane = np.asarray(rot.B_bal[:n, b["force_plane"] - 1 : b["force_plane"]])
    F = synchronous_influence(rot, f, n, inputs=plane, unbalance=False) * b["force_n"]
    out["force_error_gmm"] = [x * 1e6 for x in estimate(T, F)]
    at = synchronous_influence(rot, np.array([b["vibration_speed_hz"]]), n)[b["vibration_sensor"] - 1]
    out["unbalance_for_vibration_gmm"] = (b["vibration_m"] / np.abs(at) * 1e6).tolist()
    cov = b["noise_m"] ** 2 * np.linalg.inv(T.conj().T @ T)
    out["noise_error_gmm"] = (np.sqrt(np.diag(cov).real) * 1e6).tolist()
    return out


SETS = {
    "loop": loop_set,
    "actuator": actuator_set,
    "hinf": hinf_set,
    "saturation": saturation_set,
    "balancing": balancing_set,
}
SLOW = {"saturation"}


def measured_sensitivity(lit: Literature) -> str:
    """Markdown: the sensitivity measured by co-simulation (``amb-cosim sensitivity``) beside the
    linear loop at the run's operating point (``analyze --at operating-point``), per speed and
    axis, and, where the settings give a ``refine`` (a finer step and the parameters that go with
    it), the same measured on the finer co-simulation; empty where the document's settings name no
    ``sensitivity`` run."""
    from ...amb.analysis import sensitivity_measure as sm

    s = lit.settings.get("sensitivity")
    if not s:
        return ""
    run, band = lit.folder / s["run"], (10.0, 2000.0)
    loop, gain, _ = loop_from_run(run, at="operating-point")
    head = [
        "| speed | axis | measured | at | linear | at | level | frequency | linear within the level difference |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def table(rows: list[dict]) -> list[str]:
        out = list(head)
        for r in rows:
            lo, hi = r["flat_band_hz"]
            out.append(
                f"| {r['speed_hz']:g} Hz | {r['axis']} | {r['measured_peak']:.3f} | {r['measured_frequency_hz']:.1f} Hz | "
                f"{r['linear_peak']:.3f} | {r['linear_frequency_hz']:.1f} Hz | {r['level_difference']:+.2%} | "
                f"{r['frequency_difference']:+.2%} | {lo:.1f}-{hi:.1f} Hz |"
            )
        return out

    rows = sm.report(sm.measure(run, s["speeds"], cut=s["cut"], band=band), loop, gain, s["cut"], band)
    lines = [
        f"The sensitivity at the plant {s['cut']} measured on the co-simulated machine (`amb-cosim sensitivity "
        f"{s['run']}`: the nonlinear actuator, its motion voltage, the discrete controller) against the linear loop "
        "at the run's operating point (`amb-cosim analyze --at operating-point`).",
        "",
        *table(rows),
        "",
        "*xy*: the whole 4 x 4 loop, as `analyze` reports it; *x*, *y*: the 2 x 2 block of one axis. The last "
        "column is the band where the linear peak is within the level difference of its top: a broad peak's "
        "frequency is known only to that band.",
    ]
    refine = s.get("refine")
    if refine:
        fine = sm.measure(
            run, refine["speeds"], cut=s["cut"], band=band, step=refine["step"], parameters=refine.get("parameters")
        )
        lines += [
            "",
            f"The same co-simulated with a macro step of {refine['step'] * 1e6:g} us (the run's: "
            f"{read_run(run).step * 1e6:g} us): what is left between the two is the co-simulation's discretization, "
            "and shrinks with the step.",
            "",
            *table(sm.report(fine, loop, gain, s["cut"], band)),
        ]
    return "\n".join(lines) + "\n"
