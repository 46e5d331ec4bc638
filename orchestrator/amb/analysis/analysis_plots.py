"""Figures of ``amb-cosim analyze``: generalized Nyquist diagram, Campbell, Bode, sensitivity."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ....components.analysis.margins import ISO_14839_3, sensitivity_sigma
from ....components.analysis.nyquist import forbidden_region, s_circle, t_circle


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, axes, out: Path) -> Path:
    """Grid on every axis, write the PNG, free the figure."""
    for a in np.ravel(axes):
        a.grid(alpha=0.3, which="both")
    fig.savefig(out, dpi=110)
    _plt().close(fig)
    return out


def _polygons(ax, polys: list[np.ndarray], faces: list, edges: list, lw: float) -> None:
    """Filled polygons (complex vertices) in one collection, drawn in list order."""
    from matplotlib.collections import PolyCollection

    verts = [np.column_stack([p.real, p.imag]) for p in polys]
    ax.add_collection(PolyCollection(verts, facecolors=faces, edgecolors=edges, linewidths=lw))


def nyquist(res: dict, speed_key: str, out: Path, marks: list[tuple[complex, str, str]] = ()) -> Path:
    """Numerical ranges (hull over the sensor-error vertices) at the GND frequencies; ``marks``:
    extra points (point, matplotlib format, label), such as a document's gain limits."""
    plt = _plt()
    from matplotlib.colors import to_rgba

    s = res["speeds"][speed_key]
    fig, ax = plt.subplots(figsize=(8, 7), constrained_layout=True)
    forb = forbidden_region()
    ax.fill(forb.real, forb.imag, color="0.3", alpha=0.6, label="forbidden region -phi(K_in)")
    for val, style in ((2.0, "--"), (1.5, ":")):
        c = s_circle(val)
        ax.plot(c.real, c.imag, "b" + style, lw=0.8, label=f"|S| = {val:g}")
        c = t_circle(val)
        ax.plot(c.real, c.imag, "r" + style, lw=0.8, label=f"|T| = {val:g}")
    cmap = plt.get_cmap("viridis")
    n = len(s["_ranges"])
    faces, edges = [], []
    for i, (fq, r) in enumerate(s["_ranges"].items()):
        filled = fq % 100 == 0
        alpha = 0.8 if filled else 0.35
        faces.append(to_rgba("k" if filled else cmap(i / n), alpha))
        edges.append(to_rgba("k", alpha))
        ax.annotate(f"{fq}", (r.real.mean(), r.imag.mean()), fontsize=7, ha="center")
    _polygons(ax, list(s["_ranges"].values()), faces, edges, 0.5)
    ax.plot([-1], [0], "r+", ms=12)
    for z, fmt, label in marks:
        ax.plot([z.real], [z.imag], fmt, ms=8, label=label)
    ax.set(
        xlim=(-4, 1.5),
        ylim=(-3, 3),
        aspect="equal",
        xlabel="Re",
        ylabel="Im",
        title=f"generalized Nyquist diagram, {s['speed_hz']:g} Hz speed, 10 % sensor error\n"
        f"{'clear of' if not any(x <= 500 for x in s['unstructured_hits_hz']) else 'touching'} the "
        f"forbidden region up to 500 Hz; "
        f"{'robustly stable' if s['robustly_stable'] else 'structured hits at ' + ', '.join(f'{x:.0f}' for x in s['structured_hits_hz'][:4]) + ' Hz'}",
    )
    ax.legend(fontsize=7, loc="lower right")
    return _save(fig, ax, out)


def bending_nyquist(res: dict, speed_key: str, out: Path) -> Path:
    """Structured numerical ranges around the first bending mode (right-hand plots of Fig 29)."""
    plt = _plt()
    from matplotlib.colors import to_rgba

    s = res["speeds"][speed_key]
    freqs, polys = s["_bending"]
    fig, ax = plt.subplots(figsize=(8, 7), constrained_layout=True)
    forb = forbidden_region()
    ax.fill(forb.real, forb.imag, color="0.3", alpha=0.6, label="forbidden region -phi(K_in)")
    cmap = plt.get_cmap("plasma")
    order = np.argsort(-np.array([np.ptp(p.real) for p in polys]))  # large ranges first (Fig 29 note)
    faces = [to_rgba(cmap((freqs[i] - freqs[0]) / (freqs[-1] - freqs[0] + 1e-9)), 0.35) for i in order]
    _polygons(ax, [polys[i] for i in order], faces, [to_rgba("k", 0.35)] * len(order), 0.3)
    ax.plot([-1], [0], "r+", ms=12)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(freqs[0], freqs[-1]))
    fig.colorbar(sm, ax=ax, label="frequency [Hz]")
    ax.set(
        xlim=(-4, 2),
        ylim=(-3, 3),
        aspect="equal",
        xlabel="Re",
        ylabel="Im",
        title=f"structured Nyquist diagram near the bending mode, {s['speed_hz']:g} Hz speed",
    )
    ax.legend(fontsize=7, loc="lower right")
    return _save(fig, ax, out)


def campbell_plot(res: dict, out: Path, marks: list[tuple[float, float, str]] = ()) -> Path:
    """Whirl frequencies and damping over speed; ``marks``: extra (speed, frequency, label) points."""
    plt = _plt()
    c = res["campbell"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    colors = {"forward": "tab:red", "backward": "tab:blue", "planar": "0.4"}
    closed: dict[str, list[tuple[float, float, float]]] = {w: [] for w in colors}  # (speed, f, damping)
    free: dict[str, list[tuple[float, float]]] = {w: [] for w in colors}
    for sp, cl, ff in zip(c["speeds"], c["closed_loop"], c["free_free"]):
        for m in cl:
            closed[m["whirl"]].append((sp, m["frequency"], m["damping"]))
        for m in ff:
            free[m["whirl"]].append((sp, m["frequency"]))
    for whirl, col in colors.items():  # one line of markers per whirl kind (not one per mode)
        if closed[whirl]:
            x, fr, dmp = np.array(closed[whirl]).T
            a1.plot(x, fr, "o", ms=3, color=col, ls="none")
            a2.plot(x, dmp, "o", ms=3, color=col, ls="none")
        if free[whirl]:
            x, fr = np.array(free[whirl]).T
            a1.plot(x, fr, "x", ms=3, color=col, alpha=0.5, ls="none")
    sp = np.array(c["speeds"])
    a1.plot(sp, sp, "k--", lw=0.8, label="1x speed")
    for fc in res.get("unsupported_critical_speeds_hz", []):
        if fc <= sp[-1] * 1.2:
            a1.plot(fc, fc, "k*", ms=10)
            a1.annotate(
                f"unsupported critical {fc:.0f} Hz (Eq 11)",
                (fc, fc),
                fontsize=7,
                xytext=(-150, 15),
                textcoords="offset points",
            )
    for x, fr, label in marks:
        a1.plot(x, fr, "D", ms=7, mfc="none", mec="tab:green", mew=1.5)
        a1.annotate(label, (x, fr), fontsize=7, xytext=(8, -12), textcoords="offset points", color="tab:green")
    for lab, col in colors.items():
        a1.plot([], [], "o", color=col, label=f"closed loop, {lab}")
    a1.plot([], [], "kx", label="free-free rotor")
    a1.set(ylabel="whirl frequency [Hz]", ylim=(0, 1400), xlim=(-10, max(sp[-1], 700) + 10), title="Campbell diagram")
    a1.legend(fontsize=7)
    a2.set(xlabel="speed [Hz]", ylabel="damping ratio", yscale="log", ylim=(1e-3, 1.2))
    return _save(fig, (a1, a2), out)


def sensitivity_plot(res: dict, loop, out: Path) -> Path:
    plt = _plt()
    f = res["frequencies"]
    fig, ax = plt.subplots(figsize=(9, 5), constrained_layout=True)
    for _key, s in res["speeds"].items():
        for cut, ls in (("input", "-"), ("output", "--")):
            sv = sensitivity_sigma(loop, 2 * np.pi * s["speed_hz"], 2 * np.pi * f, cut, res["gain"])
            ax.semilogx(f, 20 * np.log10(sv), ls, label=f"{s['speed_hz']:g} Hz, plant {cut}")
    for zone, lim in ISO_14839_3:
        ax.axhline(20 * np.log10(lim), color="0.5", lw=0.8)
        ax.text(f[0], 20 * np.log10(lim) + 0.3, f"zone {zone} / next", fontsize=7)
    ax.set(xlabel="frequency [Hz]", ylabel="max singular value of S [dB]", title="sensitivity (ISO 14839-3 zones)")
    ax.legend(fontsize=7)
    return _save(fig, ax, out)


def bode_plot(res: dict, loop, out: Path) -> Path:
    """Fig 27: controller x actuator and open loop in the rotated (translation / conical) channels."""
    from ....components.controllers.position import rotation

    plt = _plt()
    f = res["frequencies"]
    w = 2 * np.pi * f
    d = loop.controller
    R1 = rotation(d.alpha1_deg if d.structure == "rotation" else -45.0)
    R2 = rotation(d.alpha2_deg if d.structure == "rotation" else 45.0)
    C = d.frequency_response(w)[:, :2, :2]
    G = loop.actuator_response(w)[:, 0]  # the x plane's (1x and 2x alike)
    R = loop.plant_response(0.0, w)[:, :2, :2]
    CG = np.einsum("ij,fjk,kl->fil", R2.T, C, R1.T) * G[:, None, None]  # diagonal in rotated coordinates
    Lr = np.einsum("ij,fjk,kl->fil", R1, R, R2) @ CG
    fig, ax = plt.subplots(2, 2, figsize=(12, 7), sharex=True, constrained_layout=True)
    for k, ls in ((0, "-"), (1, "--")):
        ax[0, 0].loglog(f, np.abs(CG[:, k, k]), ls, label=f"channel {k + 1}")
        ax[1, 0].semilogx(f, np.degrees(np.unwrap(np.angle(CG[:, k, k]))), ls)
        ax[0, 1].loglog(f, np.abs(Lr[:, k, k]), ls, label=f"channel {k + 1}")
        ax[1, 1].semilogx(f, np.degrees(np.unwrap(np.angle(Lr[:, k, k]))), ls)
    ax[0, 0].set(title="controller x actuator [N/m]")
    ax[0, 1].set(title="open loop (rotated channels, 0 Hz speed)")
    ax[1, 0].set(xlabel="frequency [Hz]", ylabel="phase [deg]")
    ax[1, 1].set(xlabel="frequency [Hz]")
    for a in ax.ravel():
        a.axvline(652.0, color="0.6", lw=0.6)
    ax[0, 0].legend(fontsize=8)
    return _save(fig, ax, out)


def per_end_plot(res: dict, out: Path) -> Path:
    """Fig 30: stable region of the per-end gain factors (1-end k1, 2-end k2)."""
    plt = _plt()
    d = res["per_end_gains"]
    k = np.array(d["k"])
    st = np.array(d["stable"], float)
    fig, ax = plt.subplots(figsize=(6, 5.5), constrained_layout=True)
    ax.contourf(k, k, st.T, levels=[-0.5, 0.5, 1.5], colors=["#f4c2c2", "#c2e0c2"])
    ax.contour(k, k, st.T, levels=[0.5], colors="k")
    se = np.array(d["stable_with_sensor_error"], float)
    ax.contour(k, k, se.T, levels=[0.5], colors="k", linestyles="--")
    ax.plot([], [], "k-", label="nominal sensors")
    ax.plot([], [], "k--", label=f"{100 * res['sensor_error']:g} % sensor error")
    ax.legend(fontsize=8, loc="lower left")
    ax.plot([1], [1], "k+", ms=12)
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="1-end gain factor k1",
        ylabel="2-end gain factor k2",
        title=f"stable per-end gains (green), {d['speed_hz']:g} Hz speed",
    )
    ticks = [0.2, 0.3, 0.5, 1, 2, 3, 5]
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_ticks(ticks, [f"{t:g}" for t in ticks])
        axis.set_minor_formatter(plt.NullFormatter())
    return _save(fig, ax, out)


def measured_sensitivity_plot(measurements, loop, gain: float, cut: str, out: Path) -> Path:
    """The sensitivity measured on the co-simulated machine (dots, per speed) over the linear
    loop's (lines): the largest singular value of the whole 4 x 4 S, with the ISO 14839-3 zones."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5), constrained_layout=True)
    for i, m in enumerate(measurements):
        colour = f"C{i}"
        f = np.geomspace(max(m.lines[0], 1.0), m.lines[-1], 3000)
        f = np.union1d(f, m.lines)
        sv = sensitivity_sigma(loop, 2 * np.pi * m.speed_hz, 2 * np.pi * f, cut, gain)
        ax.semilogx(f, 20 * np.log10(sv), "-", color=colour, lw=1, label=f"{m.speed_hz:g} Hz, linear loop")
        ax.semilogx(
            m.lines,
            20 * np.log10(m.sigma("measured", "xy")),
            ".",
            color=colour,
            ms=3,
            label=f"{m.speed_hz:g} Hz, measured",
        )
    for zone, lim in ISO_14839_3:
        ax.axhline(20 * np.log10(lim), color="0.5", lw=0.8)
        ax.text(ax.get_xlim()[0], 20 * np.log10(lim) + 0.3, f"zone {zone} / next", fontsize=7)
    ax.set(
        xlabel="frequency [Hz]",
        ylabel="max singular value of S [dB]",
        title=f"sensitivity at the plant {cut}: measured by co-simulation (multisine) and linear",
    )
    ax.legend(fontsize=7)
    return _save(fig, ax, out)
