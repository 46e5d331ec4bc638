"""``amb-cosim benchmark wie-bernstein``: Resnik's (1991) Ch 3 on the Wie-Bernstein two-mass
benchmark, reproduced and extended.

1. The text's inner loops (machine.toml ``[inner_loops]``): the closed-loop poles of
   T_inner = G / (1 + G K_inner) (Tables 3.1-3.3, 3.6) and the margins of G K_inner (Tables 3.4,
   3.7) at ``[benchmark] margins_k``.
2. Our two-loop controller (the machine's design file, ``amb-cosim design``): its range of
   stable k and the margins of G (K_inner + K_inf), beside the published figures of Resnik's
   Designs A and B (machine.toml ``[published]``).
3. The co-simulation: the machine's run (``[benchmark] run``) for every k of ``k_grid`` (the
   plant FMU's parameter k), one MCAP each, compared with the linear closed-loop prediction
   (python-control, the continuous controller), and one picture of z and u over the grid.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...fmus.packaging.export_controller import read_design
from ...models import Machine
from ..engine.config.runfile import read_run, with_parameters
from .design import inner_loop, plant_model, plant_ss, siso
from .linear import closed_loop, pulse_response, settling_time, stability_range
from .runs import impulse_on, run_case


def margins(loop) -> tuple[float, float]:
    """(gain margin, phase margin [deg]) of a SISO loop transfer (negative feedback) as the text
    tabulates them: the smallest gain increase that destabilizes (inf if none) and the phase
    margin of smallest magnitude over the gain crossovers (python-control's choice). (A loop with
    a near-integrator at 1e-6 rad/s also has a gain-*reduction* margin far below crossover, which
    python-control's ``margin`` would return as its gain margin.)"""
    import warnings

    import control

    with warnings.catch_warnings():  # python-control compares NaN phases on the way
        warnings.simplefilter("ignore", RuntimeWarning)
        gm, pm, *_ = control.stability_margins(loop, returnall=True)
    up = [g for g in np.atleast_1d(gm) if g > 1]
    pms = np.atleast_1d(pm)
    return (float(min(up)) if up else float("inf")), (float(pms[np.argmin(np.abs(pms))]) if pms.size else float("inf"))


def inner_loop_tables(m: Machine) -> dict:
    """Poles of T_inner and margins of G K_inner per printed inner loop and k."""
    import control

    out = {}
    for name in m.section("inner_loops"):
        K = inner_loop(m, name)
        rows = {}
        for k in m.section("benchmark")["margins_k"]:
            G = control.tf(siso(plant_model(m, k=k), "u", "y"))
            den = np.polyadd(np.polymul(G.den[0][0], K.den[0][0]), np.polymul(G.num[0][0], K.num[0][0]))
            poles = np.roots(np.trim_zeros(den, "f"))
            gm, pm = margins(G * K)
            rows[k] = {"poles": sorted(poles.tolist(), key=abs), "gain_margin": gm, "phase_margin_deg": pm}
        out[name] = rows
    return out


def our_design(m: Machine) -> dict:
    """Stability range, margins and settling of the machine's controller design."""
    import control

    K = control.ss(read_design(m.files["design"]))
    b = m.section("benchmark")
    lo, hi = stability_range(
        lambda k: closed_loop(plant_ss(m, k=k), K, "u", "y", ["w"], ["z"]).poles(), 0.01, 100.0, 1.0
    )
    rows = {}
    for k in b["margins_k"]:
        gm, pm = margins(control.tf(siso(plant_model(m, k=k), "u", "y")) * control.tf(-K))
        rows[k] = {"gain_margin": gm, "phase_margin_deg": pm}
    return {"states": K.nstates, "stable_k": (lo, hi), "margins": rows}


def run_grid(m: Machine, out: Path, fmi: int = 2, progress=None) -> list[dict]:
    """Co-simulate the benchmark run for every k of the grid; compare each with its linear
    prediction. Returns one dict per k (k, mcap, peak |z|, settling time, peak |u|, the largest
    deviation from the prediction relative to the peak, for z and u)."""
    import control

    b = m.section("benchmark")
    cfg0 = read_run(m.folder / b["run"])
    impulse = impulse_on(cfg0, "plant", "w")
    K = control.ss(read_design(m.files["design"]))
    rows = []
    for k in b["k_grid"]:
        cfg = with_parameters(cfg0, {"plant": {"k": float(k)}}, log_every=1)
        mcap = out / f"{m.name}_k{k:g}.mcap"
        summary, sig = run_case(cfg, mcap, fmi)
        t, z, u = sig["/plant"]["t"], sig["/plant"]["z"], sig["/controller"]["u"]
        cl = closed_loop(plant_ss(m, k=k), K, "u", "y", ["w"], ["z"])
        tl, yl = pulse_response(
            cl, impulse.args["amplitude"], impulse.args["duration"], cfg.step, cfg.stop_time - cfg.start_time
        )
        peak_z, peak_u = float(np.max(np.abs(yl[0]))), float(np.max(np.abs(yl[1])))
        rows.append(
            {
                "k": float(k),
                "label": f"k = {k:g}",
                "mcap": str(mcap),
                "status": summary["status"],
                "t": t,
                "z": z,
                "u": u,
                "t_linear": tl,
                "z_linear": yl[0],
                "u_linear": yl[1],
                "peak_z": float(np.max(np.abs(z))),
                "peak_u": float(np.max(np.abs(u))),
                "settling_time": settling_time(t, z, b["settle_band"]),
                "deviation_z": float(np.max(np.abs(z - yl[0][: z.size]))) / peak_z,
                "deviation_u": float(np.max(np.abs(u - yl[1][: u.size]))) / peak_u,
            }
        )
        if progress:
            progress(rows[-1])
    return rows


def picture(rows: list[dict], band: float, settle: float, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (az, au) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for r, c in zip(rows, plt.cm.viridis(np.linspace(0, 0.9, len(rows)))):
        az.plot(r["t"], r["z"], color=c, label=f"k = {r['k']:g}")
        az.plot(r["t_linear"], r["z_linear"], color="k", lw=0.6, ls="--")
        au.plot(r["t"], r["u"], color=c)
    az.axhspan(-band, band, color="0.9", zorder=0)
    az.axvline(settle, color="r", lw=0.8)
    az.set_ylabel("z, position of mass 2 [m]")
    az.set_title(
        "Wie-Bernstein benchmark: unit impulse on mass 2, two-loop H-infinity controller\n"
        f"co-simulation (colour) and linear prediction (dashed); band |z| < {band:g}, {settle:g} s"
    )
    az.legend(ncol=4, fontsize=8)
    au.set_ylabel("u, control force [N]")
    au.set_xlabel("t [s]")
    au.set_ylim(np.percentile(np.concatenate([r["u"] for r in rows]), [0.5, 99.5]) * 1.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def reproduce(m: Machine, out: Path, fmi: int = 2, progress=None) -> dict:
    """All three steps; writes the MCAPs, ``wie_bernstein.png`` and ``wie_bernstein.json`` into
    ``out``; returns the results (without the time series)."""
    out.mkdir(parents=True, exist_ok=True)
    b = m.section("benchmark")
    res = {
        "inner_loops": inner_loop_tables(m),
        "ours": our_design(m),
        "published": m.section("published"),
        "margins_k": b["margins_k"],
    }
    rows = run_grid(m, out, fmi, progress)
    res["pictures"] = [str(picture(rows, b["settle_band"], b["settle_time"], out / f"{m.name}.png"))]
    res["grid"] = [{k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for r in rows]
    (out / f"{m.name}.json").write_text(json.dumps(res, indent=1, default=lambda c: [c.real, c.imag]))
    res["json"] = str(out / f"{m.name}.json")
    return res


def format_report(res: dict) -> str:
    lines = ["inner loops (Resnik Tables 3.1-3.4, 3.6, 3.7): closed-loop poles of T_inner, margins of G K_inner"]
    for name, rows in res["inner_loops"].items():
        for k, r in rows.items():
            poles = ", ".join(
                f"{p.real:.4g}{p.imag:+.4g}j" if abs(p.imag) > 1e-9 else f"{p.real:.4g}"
                for p in r["poles"]
                if p.imag >= -1e-9
            )
            lines.append(
                f"  {name:<9} k = {k:<4g} GM {r['gain_margin']:6.3g}  PM {r['phase_margin_deg']:6.3g} deg  "
                f"poles {poles}"
            )
    o, pub = res["ours"], res["published"]
    lines.append(f"our two-loop controller ({o['states']} states) against Resnik's designs (Tables 3.5, 3.8)")
    lines.append(f"  {'':<14}{'ours':<22}" + "".join(f"{n:<22}" for n in pub))
    lines.append(
        f"  {'stable for':<14}{o['stable_k'][0]:.3g} < k < {o['stable_k'][1]:<11.3g}"
        + "".join(f"{d['stable_k'][0]} < k < {d['stable_k'][1]:<12}" for d in pub.values())
    )
    for i, (k, r) in enumerate(o["margins"].items()):
        lines.append(
            f"  {f'k = {k:g}':<14}GM {r['gain_margin']:<5.3g} PM {r['phase_margin_deg']:<5.3g} deg   "
            + "".join(f"GM {d['gain_margin'][i]:<5} PM {d['phase_margin_deg'][i]:<5} deg   " for d in pub.values())
        )
    lines.append("co-simulation over k (unit impulse on mass 2)")
    lines.append(f"  {'k':>5} {'peak |z|':>9} {'settled':>8} {'peak |u|':>9} {'z vs linear':>12} {'u vs linear':>12}")
    for r in res["grid"]:
        lines.append(
            f"  {r['k']:>5g} {r['peak_z']:>9.4g} {r['settling_time']:>7.3g}s {r['peak_u']:>9.4g} "
            f"{r['deviation_z'] * 100:>11.3g}% {r['deviation_u'] * 100:>11.3g}%"
        )
    return "\n".join(lines)
