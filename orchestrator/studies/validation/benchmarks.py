"""Our values for the robust-control benchmark documents, from the same study code as ``amb-cosim
benchmark`` and ``design`` (no co-simulation: each of those runs equals its linear prediction in
the benchmark's tests, so the prediction stands for it here).

Quantity sets and their keys:

* ``pole_placement`` (Ackermann 1979): ``e_matrix_2nd`` (Eq 37), ``triangle`` (Eq 38),
  ``square_centre``, ``square_half_side``, ``square_eigenvalues`` (Sec 4), ``e_matrix_dc_servo``
  (Eq 41 at the machine's c), ``sample_period`` (T: the 3000 kg pendulum poles at 45 deg),
  ``pendulum_poles`` (damped to 1/sqrt 2 at its natural frequency), ``spiral_pole`` (the first
  design's second pair as k' places it), ``first_gains`` (Eq 11 for the design file's
  eigenvalues), ``residual_<design>`` (the load's largest excursion after 10 s, % of the 10 m, at
  the sampling instants; the continuous maximum in the note);
* ``two_loop`` (Resnik 1991 Ch 3): ``inner_poles_<loop>_<k>`` (poles of T_inner), ``inner_gm_<loop>``,
  ``inner_pm_<loop>`` (margins of G K_inner at the margin k), ``design_a_stable_k``,
  ``design_a_gm``, ``design_a_pm`` (Appendix B.1.2's K_inf with Design A's inner loop),
  ``ours_stable_k``, ``ours_gm``, ``ours_pm`` (our re-synthesis, the design file);
* ``msd`` (Resnik 1991 Ch 4): ``plant_poles`` (Table 4.1), ``msd_inner_poles_<k>`` (Table 4.2: the
  text's K_inner of Sec 4.4 on our plant);
* ``lmi_servo`` (Kim, Jung, Yang 2000): ``force_constant`` (k from each printed bias force and
  current), ``bias_mass`` (the mass the vertical bias forces carry), ``printed_gains_max_real``
  (the largest real part of the closed loop with the printed F, G); ``lmi_design`` (full report
  only: the LMIs solved again): ``certified_gamma``.
"""

from __future__ import annotations

import math

import numpy as np

from ....models import machine
from .rows import Literature, nearest

G_EARTH = 9.81  # [m/s^2]


def _k_key(k: float) -> str:
    return f"{k:g}".replace(".", "_")


def pole_placement_set(lit: Literature) -> dict:
    from ....components.plants.lti_plant import LtiPlant
    from ...engine.config.runfile import read_run
    from .. import ackermann
    from ..design import acker_gains, plant_model
    from ..linear import sampled_feedback_response

    m = machine(lit.folder)
    so = ackermann.second_order(m)
    out: dict = {
        "e_matrix_2nd": np.ravel(so["E"]).tolist(),
        "triangle": np.ravel(so["vertices"]).tolist(),
        "square_centre": so["square_centre"],
        "square_half_side": so["square_half_side"],
        "square_eigenvalues": so["eigenvalues_at_centre"],
        "e_matrix_dc_servo": np.ravel(ackermann.dc_servo(m)["E"]).tolist(),
    }
    d = m.section("design")
    heavy = plant_model(m, **d["plant"])
    w = float(np.max(np.abs(np.linalg.eigvals(heavy.A).imag)))  # the pendulum's natural frequency
    out["sample_period"] = (math.pi / (4 * w), "T = (pi/4) / omega, omega of the 3000 kg pendulum")
    T = d["sample_period"]
    s = w * complex(-1, 1) / math.sqrt(2)
    z = complex(np.exp(s * T))
    out["pendulum_poles"] = (z.real, z.imag)
    k_first = acker_gains(m)
    A, B = LtiPlant(heavy).zoh(T)  # the crane FMU's own exact step
    as_printed = np.abs(np.atleast_2d(m.section("designs")["first"]))  # the text's signs: all positive
    pend = max(np.linalg.eigvals(A - B @ as_printed), key=lambda e: (abs(e.imag) > 0, -e.real))
    out["first_gains"] = (
        np.ravel(k_first).tolist(),
        f"Eq 11 with the design file's eigenvalues; the printed signs put the pendulum pair at "
        f"{pend.real:.4f}{abs(pend.imag):+.4f}j",
    )
    ev = np.linalg.eigvals(A - B @ np.atleast_2d(m.section("designs")["first"]))
    spiral = max((e for e in ev if e.imag > 0), key=lambda e: e.real)
    out["spiral_pole"] = (
        (spiral.real, spiral.imag),
        f"|z - 1| = {abs(spiral - 1):.4f}; the printed 0.3657+0.1177j has {abs(complex(0.3657, 0.1177) - 1):.4f}",
    )
    b = m.section("benchmark")
    cfg = read_run(m.folder / b["run"])
    every, h = cfg.steps["controller"], cfg.step
    steps = int(round(cfg.stop_time / h))
    t = np.arange(steps + 1) * h
    x0 = [cfg.parameters.get("plant", {}).get(f"x0_{p.name}", 0.0) for p in heavy.states]
    late = t >= b["residual_after"] - 1e-9
    sampled = late & (np.arange(steps + 1) % every == 0)
    for name, k in m.section("designs").items():
        sam, cont = [], []
        for load in b["loads"]:
            model = plant_model(m, m_L=float(load))
            ys, _ = sampled_feedback_response(model.A, model.B, model.C, np.atleast_2d(k), x0, h, every, steps)
            x_load = ys[[p.name for p in model.outputs].index("x_load")]
            sam.append(float(np.max(np.abs(x_load[sampled]))) / b["initial_displacement"] * 100)
            cont.append(float(np.max(np.abs(x_load[late]))) / b["initial_displacement"] * 100)
        out[f"residual_{name}"] = (sam, "at the sampling instants; between them " + ", ".join(f"{c:.2f}" for c in cont))
    return out


def two_loop_set(lit: Literature) -> dict:
    import control

    from ..design import inner_loop, plant_model, siso
    from ..linear import stability_range
    from ..wie_bernstein import inner_loop_tables, margins, our_design

    m = machine(lit.folder)
    out: dict = {}
    ks = m.section("benchmark")["margins_k"]
    for name, rows in inner_loop_tables(m).items():
        for k, r in rows.items():
            out[f"inner_poles_{name}_{_k_key(k)}"] = frozenset(r["poles"])
        out[f"inner_gm_{name}"] = [rows[k]["gain_margin"] for k in ks]
        out[f"inner_pm_{name}"] = [rows[k]["phase_margin_deg"] for k in ks]
    a = m.section("published")["Design A"]["k_inf_reduced"]
    K = inner_loop(m, "design_a") + control.tf(control.ss(a["A"], a["B"], a["C"], a["D"]))

    def plant(k: float):
        return control.tf(siso(plant_model(m, k=k), "u", "y"))

    lo, hi = stability_range(lambda k: control.feedback(plant(k), K).poles(), 0.01, 100.0, 1.0)
    out["design_a_stable_k"] = [lo, hi]
    mg = [margins(plant(k) * K) for k in ks]
    out["design_a_gm"] = [g for g, _ in mg]
    out["design_a_pm"] = [p for _, p in mg]
    ours = our_design(m)
    out["ours_stable_k"] = list(ours["stable_k"])
    out["ours_gm"] = [ours["margins"][k]["gain_margin"] for k in ks]
    out["ours_pm"] = [ours["margins"][k]["phase_margin_deg"] for k in ks]
    return out


def msd_set(lit: Literature) -> dict:
    import control

    from ....components.controllers.mixed_sensitivity import factored_tf
    from ..design import mimo_path, plant_model

    m = machine(lit.folder)
    s = lit.settings
    nominal = plant_model(m, k=1.0)
    out: dict = {"plant_poles": frozenset(np.linalg.eigvals(nominal.A).tolist())}
    il = m.section("inner_loop")
    tf = [
        [factored_tf(il[f"c{i}{j}"]["gain"], il[f"c{i}{j}"]["num"], il[f"c{i}{j}"]["den"]) for j in (1, 2)]
        for i in (1, 2)
    ]
    K = control.ss(
        control.tf(
            [[tf[i][j].num[0][0] for j in range(2)] for i in range(2)],
            [[tf[i][j].den[0][0] for j in range(2)] for i in range(2)],
        )
    )
    note = _msd_readings(lit, nominal, K)
    for k in s["inner_k"]:
        A, B, C = mimo_path(plant_model(m, k=k), s["controls"], s["measurements"])
        G = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
        out[f"msd_inner_poles_{_k_key(k)}"] = (frozenset(control.feedback(G, K).poles().tolist()), note)
    return out


def _msd_readings(lit: Literature, nominal, K) -> str:
    """Why Table 4.2 cannot be the printed plant's: the stiffness entry of mass 2 (the A row the OCR
    lost) that Table 4.1 leaves, given the legible rows of masses 1 and 3 and a symmetric spring
    network (the trace of M^-1 K is the sum of the squared frequencies); and the closest Table 4.2
    (k = 1) any other reading gives: the two forces and the two sensors on any of the three masses,
    either feedback sign, K_inner or its transpose."""
    import itertools

    import control

    w2 = sum(re * re + im * im for re, im in machine(lit.folder).section("benchmark")["published_poles"])
    stiff = -nominal.A[3:, :3]  # M^-1 K (positions -> accelerations)
    k22 = w2 - stiff[0, 0] - stiff[2, 2]
    printed = [v for r in lit.rows if r.key == "msd_inner_poles_1" for v in r.printed.values]
    printed += [complex(v).conjugate() for v in printed if complex(v).imag]
    Ks = [K, control.ss(K.A.T, K.C.T, K.B.T, K.D.T)]

    def error(inp, outp, Kx, sign) -> float:
        C = np.zeros((2, 6))
        C[0, outp[0]] = C[1, outp[1]] = 1.0
        G = control.ss(nominal.A, nominal.B[:, list(inp)], C, np.zeros((2, 2)))
        p = control.feedback(G, Kx, sign=sign).poles()
        if len(p) != len(printed):
            return math.inf
        return max(abs(o - q) / abs(q) for o, q in zip(nearest(list(p), tuple(printed)), printed))

    ours = error((0, 1), (0, 2), K, -1)
    others = [
        error(i, o, Kx, sign)
        for i, o, Kx, sign in itertools.product(
            itertools.permutations(range(3), 2), itertools.permutations(range(3), 2), Ks, (-1, 1)
        )
        if not (i == (0, 1) and o == (0, 2) and Kx is K and sign == -1)
    ]
    return (
        f"Table 4.1 and the legible rows leave mass 2 the stiffness {k22:.3f} (ours {stiff[1, 1]:.3g}); the k = 1 "
        f"column at worst {ours:.0%} off, with the best of {len(others)} other readings {min(others):.0%}"
    )


def lmi_servo_set(lit: Literature) -> dict:
    import tomllib

    from ....components.voltage_amb import VoltageAmbModel

    m = machine(lit.folder)
    plant = VoltageAmbModel.from_dict(m.load("plant"))
    s = lit.settings
    out: dict = {
        "force_constant": [plant.F[mg] * plant.W**2 / plant.I[mg] ** 2 for mg in s["bias_magnets"]],
        "bias_mass": (plant.levitation_force() / G_EARTH, f"2 (F_1 - F_2) / g, g = {G_EARTH}"),
    }
    g = tomllib.loads((lit.folder / s["printed_gains"]).read_text())
    F, G = np.array(g["F"]), np.array(g["G"])
    A, B = plant.servo(0.0)

    def worst(F_):
        return float(np.max(np.linalg.eigvals(A + B @ np.hstack([F_, G])).real))

    swap = np.array(s["left_right_swap"])  # the state order with the two bearings exchanged
    F4 = F.copy()
    F4[3] = F[2][swap]
    out["printed_gains_max_real"] = (
        worst(F),
        f"with F's 4th row restored as the 3rd's left-right mirror (as rows 1-2 are): {worst(F4):+.0f}",
    )
    return out


def lmi_design_set(lit: Literature) -> dict:
    """The LMI design of ``design-servo`` solved again (into a temporary file): its certified gamma."""
    import tempfile
    from pathlib import Path

    from ...amb.analysis.servo_design import design_servo

    with tempfile.TemporaryDirectory() as tmp:
        d = design_servo(machine(lit.folder), Path(tmp) / "servo.toml")
    return {"certified_gamma": d["gamma"]}


SETS = {
    "pole_placement": pole_placement_set,
    "two_loop": two_loop_set,
    "msd": msd_set,
    "lmi_servo": lmi_servo_set,
    "lmi_design": lmi_design_set,
}
SLOW = {"lmi_design"}
