"""``amb-cosim benchmark msd``: Resnik's (1991) Ch 4 MIMO mass-spring-dashpot plant.

1. The plant (model ``mass_spring_dashpot``) against Table 4.1's nominal poles.
2. Our robust multivariable PD (the machine's design file, ``amb-cosim design``): the slowest
   closed-loop decay rate on a fine grid of the uncertainty 0.5 <= k <= 2, and the range of k it
   is stable for.
3. The co-simulation (plant FMU, controller FMU) of a unit impulse on mass 3 for every k of
   ``k_grid``, one MCAP each, against the linear closed-loop prediction (python-control, the
   continuous controller), the settling of z1 = x1 and z2 = x3, and one picture.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...fmus.packaging.export_controller import read_design
from ...models import Machine
from ..engine.config.runfile import read_run, with_parameters
from .design import plant_model, plant_ss
from .linear import closed_loop, pulse_response, settling_time, stability_range
from .runs import impulse_on, run_case

OUTPUTS, CONTROLS = ["y1", "y2"], ["u1", "u2"]
SEARCH = (0.01, 100.0)  # [N/m] where the range of stable k is searched


def loop(m: Machine, K, k: float):
    """From w to [y1, y2, u1, u2] at spring constant k."""
    return closed_loop(plant_ss(m, k=k), K, CONTROLS, OUTPUTS, ["w"], OUTPUTS)


def reproduce(m: Machine, out: Path, fmi: int = 2, progress=None) -> dict:
    import control

    out.mkdir(parents=True, exist_ok=True)
    b = m.section("benchmark")
    nominal = np.linalg.eigvals(plant_model(m).A)
    K = control.ss(read_design(m.files["design"]))
    fine = np.linspace(b["k_grid"][0], b["k_grid"][-1], b["check_grid"])
    worst = max(float(np.max(loop(m, K, k).poles().real)) for k in fine)
    lo, hi = stability_range(lambda k: loop(m, K, k).poles(), *SEARCH, 1.0)
    cfg0 = read_run(m.folder / b["run"])
    imp = impulse_on(cfg0, "plant", "w")
    rows = []
    for k in b["k_grid"]:
        cfg = with_parameters(cfg0, {"plant": {"k": float(k)}}, log_every=1)
        mcap = out / f"{m.name}_k{k:g}.mcap"
        summary, sig = run_case(cfg, mcap, fmi)
        t = sig["/plant"]["t"]
        got = np.array([sig["/plant"][n] for n in OUTPUTS] + [sig["/controller"][n] for n in CONTROLS])
        _, want = pulse_response(
            loop(m, K, k), imp.args["amplitude"], imp.args["duration"], cfg.step, cfg.stop_time - cfg.start_time
        )
        want = want[:, : t.size]
        dev = np.max(np.abs(got - want), axis=1) / np.max(np.abs(want), axis=1)
        rows.append(
            {
                "k": float(k),
                "label": f"k = {k:g}",
                "mcap": str(mcap),
                "status": summary["status"],
                "t": t,
                "signals": got,
                "linear": want,
                "peak": {n: float(np.max(np.abs(x))) for n, x in zip(OUTPUTS + CONTROLS, got)},
                "settling_time": max(settling_time(t, got[i], b["settle_band"]) for i in range(2)),
                "deviation": dict(zip(OUTPUTS + CONTROLS, dev.tolist())),
            }
        )
        if progress:
            progress(rows[-1])
    res = {
        "nominal_poles": sorted([[p.real, p.imag] for p in nominal if p.imag > 0], key=lambda p: p[1]),
        "published_poles": b["published_poles"],
        "states": K.nstates,
        "worst_decay_rate": worst,
        "stable_k": [lo, hi],
        "grid": [{x: y for x, y in r.items() if x not in ("t", "signals", "linear")} for r in rows],
    }
    res["pictures"] = [str(picture(rows, b, out / f"{m.name}.png"))]
    (out / f"{m.name}.json").write_text(json.dumps(res, indent=1))
    res["json"] = str(out / f"{m.name}.json")
    return res


def picture(rows: list[dict], b: dict, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    names = ["z1 = x1, mass 1 [m]", "z2 = x3, mass 3 [m]", "u1 on mass 1 [N]", "u2 on mass 2 [N]"]
    for r, c in zip(rows, plt.cm.viridis(np.linspace(0, 0.9, len(rows)))):
        for i, ax in enumerate(axes.T.ravel()):
            ax.plot(r["t"], r["signals"][i], color=c, lw=1, label=r["label"] if i == 0 else None)
            ax.plot(r["t"], r["linear"][i], "k--", lw=0.5)
    for i, ax in enumerate(axes.T.ravel()):
        ax.set_ylabel(names[i])
        if i < 2:
            ax.axhspan(-b["settle_band"], b["settle_band"], color="0.9", zorder=0)
            ax.axvline(b["settle_time"], color="r", lw=0.8)
    axes[0, 0].legend(fontsize=7, ncol=2)
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 1].set_xlabel("t [s]")
    fig.suptitle(
        "MIMO mass-spring-dashpot (Resnik Ch 4): unit impulse on mass 3, robust PD; "
        "co-simulation (colour), linear prediction (dashed)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def format_report(res: dict) -> str:
    lines = [
        "plant (Resnik Sec 4.2-4.3): nominal poles "
        + ", ".join(f"{re:.4g}+/-{im:.4g}j" for re, im in res["nominal_poles"])
        + "   (Table 4.1: "
        + ", ".join(f"{re:g}+/-{im:g}j" for re, im in res["published_poles"])
        + ")",
        f"our robust PD ({res['states']} states): slowest decay rate over 0.5 <= k <= 2 "
        f"{-res['worst_decay_rate']:.3g} 1/s, stable for k > {res['stable_k'][0]:.3g}"
        + (f" up to {res['stable_k'][1]:.3g}" if res["stable_k"][1] < SEARCH[1] else f" (searched to {SEARCH[1]:g})"),
        "co-simulation over k (unit impulse on mass 3)",
        f"  {'k':>5} {'peak z1':>9} {'peak z2':>9} {'settled':>8} {'peak u1':>8} {'peak u2':>8} {'max dev. from linear':>21}",
    ]
    for r in res["grid"]:
        p = r["peak"]
        lines.append(
            f"  {r['k']:>5g} {p['y1']:>9.4g} {p['y2']:>9.4g} {r['settling_time']:>7.3g}s {p['u1']:>8.4g} "
            f"{p['u2']:>8.4g} {max(r['deviation'].values()) * 100:>20.3g}%"
        )
    return "\n".join(lines)
