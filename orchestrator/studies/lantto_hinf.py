"""``amb-cosim benchmark lantto-hinf``: Lantto's (1999) worst-frequency H-infinity designs (Sec 3.2)
re-synthesized, and the elastic-rotor design run on the test machine.

1. Eq 17: the point mass (Eq 15) on the Fig 13 layout (:mod:`components.controllers.point_mass_hinf`)
   for each p_weight of ``hinf.toml``; gamma against 7.84 / 4.35 / 4.22, the controller (far poles
   and zeros dropped) read as LP(f, zeta) (kp + kd s) against Eq 17.
2. Eq 21: the same with the first bending mode (Eq 19, made slightly unstable); gamma against
   4.51 and the all-pass pair against Eq 21.
3. The Eq 21 controller on every axis of the test machine (export_controller, tustin at the
   machine's 10 us): its stable gain range from the loop analysis (``analyze``'s gain_range at
   0 Hz), and the hammer co-simulated (``hammer_hinf.toml``) at the nominal gain (saturating
   actuator) and, with the linear actuator, at 0.9 and 1.1 times both limits of that range, one
   MCAP each; a picture of the controllers and the hammer responses.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

from ...components import CHANNELS
from ...components.analysis.margins import gain_range
from ...components.controllers.point_mass_hinf import (
    Fig13,
    drop_far,
    factors,
    rotor_model,
    synthesize,
)
from ...fmus.packaging.export_controller import export_controller
from ...models import Machine
from ..amb.analysis.analyze import loop_from_run
from ..engine.config.runfile import read_run, with_parameters
from .runs import run_case

HZ = 2 * np.pi


def settings(m: Machine) -> dict:
    """hinf.toml of the machine, with the actuator and rotor numbers it refers to."""
    f = m.folder / "hinf.toml"
    if not f.is_file():
        raise ValueError(f"machine {m.name!r} has no hinf.toml ({f})")
    d = tomllib.loads(f.read_text())
    act, rot = m.load("actuator"), m.load("rotor")
    d["F_max"] = act["table_C2"]["load_capacity"][0]
    d["omega_f"] = HZ * act["table_C2"]["force_bandwidth"]
    d["h_f"] = act["linear"]["h_f0"]
    m3, k3 = rot["M"][2], rot["K"][2]
    v3 = rot["B_b"][2][1] * rot["C_S"][1][2]  # 3rd mode at the 2-end bearing and sensor
    d["bending"] = (m3, 2 * d["synthesis"]["bending_damping_ratio"] * np.sqrt(m3 * k3), k3, v3)
    return d


def designs(d: dict) -> dict:
    """gamma, the full and the reduced controller, and the factors of each design."""
    pm, sy = d["point_mass"], d["synthesis"]
    out = {}
    cases = [(f"p_weight {pw * 1e6:g} um", pw, None) for pw in sy["p_weights"]]
    cases.append(("Eq 21 (bending)", sy["bending_p_weight"], d["bending"]))
    for name, pw, bending in cases:
        w = Fig13(pw, d["F_max"], d["omega_f"], sy["z1_roll_off"], d["h_f"])
        gamma, C = synthesize(rotor_model(pm["m_r"], pm["c_r"], bending), w)
        Cr = drop_far(C, sy["far"])
        out[name] = {"p_weight": pw, "gamma": gamma, "states": C.nstates, "reduced": Cr, "factors": factors(Cr)}
    return out


def text_controller(p: dict, k: int | None = None):
    """A printed design as a TransferFunction: LP(f, zeta) (kp + kd s) [times the all-pass]."""
    import control

    g = (lambda key: p[key][k]) if k is not None else (lambda key: p[key])
    wl = HZ * g("lowpass_hz")
    C = control.tf([wl**2], [1, 2 * g("lowpass_zeta") * wl, wl**2]) * control.tf([g("kd"), g("kp")], [1])
    if "allpass_zero_hz" in p:
        wz, wp = HZ * p["allpass_zero_hz"], HZ * p["allpass_pole_hz"]
        C = (
            C
            * control.tf([1, 2 * p["allpass_zero_zeta"] * wz, wz**2], [1, 2 * p["allpass_pole_zeta"] * wp, wp**2])
            * (wp / wz) ** 2
        )
    return C


def export_on_every_axis(C, path: Path, Ts: float, fmi: int = 2) -> Path:
    """The SISO controller i = -C y on each of the four axes as one controller FMU (y_* -> i_ref_*)."""
    import control

    K = control.ss(-C)
    diag = control.append(*([K] * len(CHANNELS)))
    return export_controller(
        diag,
        path,
        inputs=[f"y_{c}" for c in CHANNELS],
        outputs=[f"i_ref_{c}" for c in CHANNELS],
        Ts=Ts,
        method="tustin",
        fmi=fmi,
        input_unit="m",
        output_unit="A",
        name=path.stem,
        description="Lantto 1999 Eq 21 (re-synthesized) on every axis, i = -C y",
    )


def hammer_runs(m: Machine, d: dict, C, out: Path, fmi: int, progress=None) -> dict:
    h = d["hammer"]
    fmu = export_on_every_axis(C, out / "LanttoEq21.fmu", h["sample_period"], fmi)
    run = m.folder / h["run"]
    loop, _, _ = loop_from_run(run, fmi=fmi, swap={"controller": fmu})
    lo, hi = gain_range(loop, 0.0)
    cfg0 = read_run(run)
    # (label, gain, linear actuator): the nominal hammer as shipped (saturating actuator), and the
    # linear loop just inside and outside both ends of the analysed range, run longer to show growth
    cases = [("nominal", 1.0, False)]
    for end, g in (("lower", lo), ("upper", hi)):
        if np.isfinite(g) and g > 0:
            cases += [(f"{f:g} x {end} limit, linear", f * g, True) for f in (0.9, 1.1)]
    rows = []
    for label, gain, linear in cases:
        cfg = with_parameters(
            cfg0,
            {"controller": {"gain": float(gain)}, "actuator": {"linear": linear}},
            stop_time=cfg0.stop_time * (h["linear_run_factor"] if linear else 1),
        )
        mcap = out / f"hammer_eq21_gain{gain:.4g}{'_linear' if linear else ''}.mcap"
        summary, sig = run_case(cfg, mcap, fmi, swap={"controller": fmu})
        t, y = sig["/rotor"]["t"], sig["/rotor"]["y_1x"]
        window = h["growth_window"]
        end_t = t[-1]
        window = min(window, (end_t - t[0]) / 2)  # a run stopped early (at a limit) has less to compare
        last = np.max(np.abs(y[t >= end_t - window]))
        before = np.max(np.abs(y[(t >= end_t - 2 * window) & (t < end_t - window)]))
        rows.append(
            {
                "label": f"gain {gain:.4g} ({label})",
                "gain": float(gain),
                "linear": linear,
                "mcap": str(mcap),
                "status": summary["status"],
                "peak_um": float(np.max(np.abs(y))) * 1e6,
                "growth": float(last / before),
                "t": t,
                "y_1x": y,
                "analysis_stable": bool(loop.is_stable(0.0, gain)),
            }
        )
        if progress:
            progress(rows[-1])
    return {"fmu": str(fmu), "gain_range": [float(lo), float(hi)], "runs": rows}


def picture(res: dict, d: dict, hammer: dict, out: Path) -> Path:
    import control
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = np.geomspace(10, 3000, 600)
    fig, (am, ph, hy) = plt.subplots(1, 3, figsize=(16, 5))
    pub = d["published"]
    for k, (name, r) in enumerate(res.items()):
        text = text_controller(pub["eq17"], k) if k < len(pub["eq17"]["gamma"]) else text_controller(pub["eq21"])
        for C, ls, lab in ((r["reduced"], "-", f"ours {name}, gamma {r['gamma']:.3g}"), (text, "--", None)):
            g = np.array([control.evalfr(C, 1j * HZ * x) for x in f])
            (line,) = am.loglog(f, np.abs(g), ls=ls, label=lab, color=f"C{k}")
            ph.semilogx(f, np.degrees(np.unwrap(np.angle(g))), ls=ls, color=line.get_color())
    am.axvline(652, color="0.5", lw=0.8)
    am.set_title("controllers C(s) [A/m]: ours (solid), Lantto Eq 17/21 (dashed)", fontsize=10)
    am.set_xlabel("f [Hz]")
    am.legend(fontsize=7)
    ph.set_title("phase [deg]; grey: first bending mode 652 Hz", fontsize=10)
    ph.axvline(652, color="0.5", lw=0.8)
    ph.set_xlabel("f [Hz]")
    for r in hammer["runs"]:
        hy.plot(r["t"] * 1e3, r["y_1x"] * 1e6, lw=0.8, label=f"{r['label']}: {r['status']}")
    lo, hi = hammer["gain_range"]
    hy.set_title(
        f"hammer on the test machine, Eq 21 on every axis\nstable gain range {lo:.3g} - {hi:.3g} (analysis)",
        fontsize=10,
    )
    hy.set_xlabel("t [ms]")
    hy.set_ylabel("y_1x [um]")
    hy.set_ylim(-300, 300)
    hy.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def reproduce(m: Machine, out: Path, fmi: int = 2, progress=None) -> dict:
    """All three steps; writes the MCAPs, the controller FMU, ``lantto_hinf.png`` and
    ``lantto_hinf.json`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    d = settings(m)
    res = designs(d)
    hammer = hammer_runs(m, d, res["Eq 21 (bending)"]["reduced"], out, fmi, progress)
    pictures = [str(picture(res, d, hammer, out / "lantto_hinf.png"))]
    public = {
        "designs": {k: {x: y for x, y in v.items() if x != "reduced"} for k, v in res.items()},
        "published": d["published"],
        "hammer": {
            **hammer,
            "runs": [{k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for r in hammer["runs"]],
        },
    }
    (out / "lantto_hinf.json").write_text(json.dumps(public, indent=1))
    return {**public, "pictures": pictures, "json": str(out / "lantto_hinf.json")}


def format_report(res: dict) -> str:
    pub = res["published"]
    lines = [
        "Fig 13 H-infinity designs (Lantto Sec 3.2): ours against Eq 17 / Eq 21",
        f"  {'design':<20} {'gamma':>13} {'low-pass':>24} {'kp [A/m]':>16} {'kd [A s/m]':>14}",
    ]
    for k, (name, r) in enumerate(res["designs"].items()):
        p = {key: v[k] for key, v in pub["eq17"].items()} if k < len(pub["eq17"]["gamma"]) else pub["eq21"]
        fa = r["factors"]
        lp = fa["pole_pairs"][0]
        lines.append(
            f"  {name:<20} {r['gamma']:>5.3f} ({p['gamma']:<5}) {lp[0]:>6.0f} Hz {lp[1]:.2f} "
            f"({p['lowpass_hz']:g}, {p['lowpass_zeta']:g}) {fa['kp']:>7.0f} ({p['kp']:g}) "
            f"{fa['kd']:>5.1f} ({p['kd']:g})"
        )
        if "allpass_zero_hz" in p:
            z, q = fa["zero_pairs"], fa["pole_pairs"][1:]
            lines.append(
                f"  {'':<20} all-pass zeros {z[0][0]:.0f} Hz, zeta {z[0][1]:.3f} ({p['allpass_zero_hz']:g}, "
                f"{p['allpass_zero_zeta']:g}); poles {q[0][0]:.0f} Hz, zeta {q[0][1]:.3f} "
                f"({p['allpass_pole_hz']:g}, {p['allpass_pole_zeta']:g})"
            )
    h = res["hammer"]
    lines.append(
        f"Eq 21 on every axis of the test machine: stable gain range {h['gain_range'][0]:.3g} - "
        f"{h['gain_range'][1]:.3g} (loop analysis, 0 Hz)"
    )
    for r in h["runs"]:
        verdict = "decays" if r["status"] == "ok" and r["growth"] < 1 else "grows"
        lines.append(
            f"  hammer, {r['label']:<36} {r['status']:<9} peak {r['peak_um']:9.4g} um, growth over the "
            f"last window {r['growth']:6.3g}: {verdict:<7} (analysis: {'stable' if r['analysis_stable'] else 'unstable'})"
        )
    return "\n".join(lines)
