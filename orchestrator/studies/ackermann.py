"""``amb-cosim benchmark ackermann``: the three examples of Ackermann (1979), Sec 4.

1. The second-order discrete system (Eq 36-38): E of Eq 16, the unit circle mapped into the
   k1-k2 plane (the stability triangle), the largest axis-parallel square inside it (the most
   wordlength-robust gain) and its eigenvalues; a picture of the region, the square and the
   images of smaller circles.
2. The DC servo (Eq 39-41) at the load c: E, and the design point's eigenvalues and damping with
   every combination of the rate and current sensors failed (their gains zero).
3. The crane (Eq 42-43): Ackermann's formula for the first design step's eigenvalues against the
   printed k', and the co-simulation of the sampled-data loop (crane FMU stepped at T/16, the
   state-feedback FMU sampling at T) for our design and both printed ones at both loads: the
   residual load oscillation after 10 s, the largest force, the deviation from the exact
   sampled-data prediction; one MCAP per case and a picture.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...components.controllers.pole_placement import (
    circle_region_vertices,
    e_matrix,
    gains,
    largest_cube,
)
from ...fmus.packaging.export_controller import export_controller, read_design, state_feedback
from ...models import Machine
from ..engine.config.runfile import read_run, with_parameters
from .design import acker_gains, plant_model
from .linear import sampled_feedback_response
from .runs import run_case


def second_order(m: Machine) -> dict:
    s = m.section("second_order")
    E = e_matrix(s["A"], s["b"])
    V = circle_region_vertices(E, *s["region"])
    centre, half = largest_cube(V)
    A, b = np.array(s["A"], float), np.array(s["b"], float)
    ev = np.linalg.eigvals(A - np.outer(b, centre))
    return {
        "E": E.tolist(),
        "vertices": V.tolist(),
        "square_centre": centre.tolist(),
        "square_half_side": half,
        "eigenvalues_at_centre": sorted(ev.real.tolist()),
        "A": s["A"],
        "b": s["b"],
        "region": s["region"],
    }


def damping(poles) -> float:
    """The smallest damping ratio of a set of s-plane eigenvalues."""
    p = np.asarray(poles)
    return float(np.min(-p.real / np.abs(p)))


def dc_servo(m: Machine) -> dict:
    s = m.section("dc_servo")
    c = s["c"]
    A = np.array([[0, 1, 0], [0, -c, 1], [0, -1, -1]], float)
    b = np.array([0, 0, 1.0])
    k = np.array(s["k"], float)
    cases = {}
    for failed in ((), (1,), (2,), (1, 2)):
        kk = k.copy()
        kk[list(failed)] = 0.0
        ev = np.linalg.eigvals(A - np.outer(b, kk))
        cases["+".join(f"x{i + 1}" for i in failed) or "none"] = {
            "k": kk.tolist(),
            "eigenvalues": ev.tolist(),
            "damping": damping(ev),
        }
    return {"c": c, "E": e_matrix(A, b).tolist(), "k": k.tolist(), "sensor_failures": cases}


def _crane_design_fmus(m: Machine, out: Path, fmi: int) -> dict[str, Path | None]:
    """The controllers compared: ours (the design file, built by the resolver: None) and the
    printed gains, exported with the design file's settings."""
    from ...fmus.packaging.export_controller import export_settings

    kw = export_settings(m.files["design"])
    out_fmus = {"ours (Eq 11)": None}
    for name, k in m.section("designs").items():
        out_fmus[f"text, {name}"] = export_controller(
            state_feedback(k), out / f"crane_{name}.fmu", fmi=fmi, name=f"CraneFeedback_{name}", **kw
        )
    return out_fmus


def crane_runs(m: Machine, out: Path, fmi: int = 2, progress=None) -> list[dict]:
    b = m.section("benchmark")
    cfg0 = read_run(m.folder / b["run"])
    every = cfg0.steps["controller"]
    x0 = [cfg0.parameters.get("plant", {}).get(f"x0_{p.name}", 0.0) for p in plant_model(m).states]
    gains_of = {"ours (Eq 11)": np.asarray(read_design(m.files["design"]).D, float) * -1}
    gains_of.update({f"text, {n}": np.atleast_2d(k) for n, k in m.section("designs").items()})
    rows = []
    for design, fmu in _crane_design_fmus(m, out, fmi).items():
        for load in b["loads"]:
            cfg = with_parameters(cfg0, {"plant": {"m_L": float(load)}})
            tag = design.split()[-1].strip("()").replace(" ", "_").replace(".", "").lower()
            mcap = out / f"crane_{tag}_{load:g}kg.mcap"
            _, sig = run_case(cfg, mcap, fmi, swap={"controller": fmu} if fmu else None)
            t, xl, u = sig["/plant"]["t"], sig["/plant"]["x_load"], sig["/controller"]["u"]
            model = plant_model(m, m_L=float(load))
            ys, us = sampled_feedback_response(
                model.A, model.B, model.C, gains_of[design], x0, cfg.step, every, t.size - 1
            )
            late = t >= b["residual_after"] - 1e-9
            rows.append(
                {
                    "design": design,
                    "load": float(load),
                    "label": f"{design}, {load:g} kg",
                    "mcap": str(mcap),
                    "t": t,
                    "x_load": xl,
                    "u": u,
                    "x_load_linear": ys[-1],
                    "u_linear": us,
                    "residual_percent": float(np.max(np.abs(xl[late]))) / b["initial_displacement"] * 100,
                    "max_force": float(np.max(np.abs(u))),
                    "deviation_x_load": float(np.max(np.abs(xl - ys[-1])) / np.max(np.abs(ys[-1]))),
                    "deviation_u": float(np.max(np.abs(u - us)) / np.max(np.abs(us))),
                }
            )
            if progress:
                progress(rows[-1])
    return rows


def picture(so: dict, rows: list[dict], residual_after: float, out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(13, 6.5))
    ax = fig.add_subplot(1, 2, 1)
    E = np.array(so["E"])
    for r, ls in ((1.0, "-"), (0.75, "--"), (0.5, ":")):
        th = np.linspace(0, np.pi, 200)  # the circle's complex pairs, and its real crossings
        edge = np.array([gains(E, [1, -2 * r * np.cos(a), r * r]) for a in th])
        V = circle_region_vertices(E, -r, r)
        tri = np.vstack([V, V[:1]])
        ax.plot(tri[:, 0], tri[:, 1], "k", ls=ls, lw=1.2, label=f"|z| < {r:g}")
        ax.plot(edge[:, 0], edge[:, 1], color="tab:blue", ls=ls, lw=2.5, alpha=0.5)
    V = np.array(so["vertices"])
    for v, name in zip(V, ("(z+1)^2", "(z+1)(z-1)", "(z-1)^2")):
        ax.annotate(f"{name}\n[{v[0]:g}, {v[1]:g}]", v, fontsize=8, textcoords="offset points", xytext=(4, 4))
    c, h = np.array(so["square_centre"]), so["square_half_side"]
    ax.add_patch(plt.Rectangle(c - h, 2 * h, 2 * h, fill=False, color="tab:red", lw=1.5))
    ax.plot(*c, "r+")
    ax.set_title(
        f"Ackermann Fig 4: unit circle -> stability triangle\nlargest square: centre "
        f"[{c[0]:.4f}, {c[1]:.4f}], half side {h:.4f} (= 16/11)",
        fontsize=10,
    )
    ax.set_xlabel("k1")
    ax.set_ylabel("k2")
    ax.legend(fontsize=8, title="eigenvalues in (blue: complex-pair edge)", title_fontsize=8)
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(2, 2, 2)
    ax3 = fig.add_subplot(2, 2, 4, sharex=ax2)
    for r in rows:
        (line,) = ax2.plot(r["t"], r["x_load"], lw=1, label=r["label"])
        ax2.plot(r["t"], r["x_load_linear"], "k--", lw=0.5)
        ax3.step(r["t"], r["u"], where="post", color=line.get_color(), lw=0.8)
    ax2.axvline(residual_after, color="r", lw=0.8)
    ax2.set_ylabel("load position [m]")
    ax2.set_title("crane, sampled-data loop (T = pi/8): co-simulation, exact prediction dashed", fontsize=10)
    ax2.legend(fontsize=7, ncol=2)
    ax3.set_ylabel("crab force u [N]")
    ax3.set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def reproduce(m: Machine, out: Path, fmi: int = 2, progress=None) -> dict:
    """All three examples; writes the MCAPs, ``ackermann.png`` and ``ackermann.json`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    b = m.section("benchmark")
    so = second_order(m)
    res = {
        "second_order": so,
        "dc_servo": dc_servo(m),
        "crane": {
            "acker": acker_gains(m).tolist(),
            "printed_first": m.section("designs")["first"],
            "published_residual": b["published_residual"],
            "loads": b["loads"],
        },
    }
    rows = crane_runs(m, out, fmi, progress)
    res["crane"]["runs"] = [{k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for r in rows]
    res["pictures"] = [str(picture(so, rows, b["residual_after"], out / "ackermann.png"))]
    (out / "ackermann.json").write_text(json.dumps(res, indent=1, default=lambda c: [c.real, c.imag]))
    res["json"] = str(out / "ackermann.json")
    return res


def format_report(res: dict) -> str:
    so, dc, cr = res["second_order"], res["dc_servo"], res["crane"]
    c = so["square_centre"]
    lines = [
        "second-order discrete system (Eq 36-38)",
        f"  E = {np.round(so['E'], 6).tolist()}   (Eq 37: [[5, 6], [6, 4], [4, -8]])",
        f"  stability triangle {np.round(so['vertices'], 6).tolist()}   (Eq 38: [21 6], [-1 -14], [-3 -10])",
        (
            f"  largest square: centre [{c[0]:.6f}, {c[1]:.6f}], half side {so['square_half_side']:.6f} "
            f"(text: [-0.454545, -10.727272], 1.454545); eigenvalues "
            f"{', '.join(f'{z:.3f}' for z in so['eigenvalues_at_centre'])} (text: 0.132, 0.686)"
        ),
        f"DC servo (Eq 39-41), c = {dc['c']:g}: E = {np.round(dc['E'], 6).tolist()}",
        f"  k = {dc['k']}: smallest damping with failed sensors: "
        + ", ".join(f"{name} {d['damping']:.3f}" for name, d in dc["sensor_failures"].items())
        + " (1/sqrt(2) = 0.707)",
        "crane (Eq 42-43), T = pi/8",
        (
            f"  Eq 11 for the first step's eigenvalues: k' = [{', '.join(f'{x:.2f}' for x in cr['acker'])}]   "
            f"(text: {cr['printed_first']})"
        ),
        f"  {'design, load':<28} {'residual':>9} {'text':>6} {'max |u|':>9} {'x_load vs exact':>16}",
    ]
    pub = cr["published_residual"]
    for r in cr["runs"]:
        key = r["design"].split()[-1]
        text = f"{pub[key][cr['loads'].index(r['load'])]:g}%" if key in pub else ""
        lines.append(
            f"  {r['label']:<28} {r['residual_percent']:>8.2f}% {text:>6} {r['max_force']:>8.0f}N "
            f"{r['deviation_x_load']:>15.2g}"
        )
    return "\n".join(lines)
