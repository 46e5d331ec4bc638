"""Figures of the validation report: the documents' figures drawn with our models, the printed
values that belong to them marked beside ours (the printed values read from the rows of the
machine's literature.toml, never typed here).

Per quantity set (``FIGURES``), each function takes the document and the folder to draw into and
returns its (file, caption) pairs:

* ``loop`` (Lantto 1999): the generalized Nyquist diagram of Fig 29 at rest with the gain limits
  (the points -1/k on the negative real axis), the Campbell diagram with the critical speeds of
  Eq 11 and Sec 4.3, Fig 34's p_sat (Eq 36), Fig 41's robust-stability margins of the k_unb
  schedule over speed (Eq 43 with phi(K_in));
* ``saturation`` (Lantto 1999): Fig 33 and Fig 35, the shipped run files co-simulated;
* ``actuator`` (Lantto 1999): Fig 32, the ranges scaled by g_rel(a, w) with the sensor error of
  Fig 29, from ``describe``;
* ``pole_placement`` (Ackermann 1979): Fig 5, the DC servo's boundaries A and B in the k2-k3
  plane with the text's first choice; Fig 6, Fig 2's circle mapped into the k3-k4 plane of the
  crane for both loads, with the text's two designs;
* ``lmi_servo`` (Kim, Jung, Yang 2000): Fig 4, T and S of our LMI servo at Table 2's vertices.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ....models import machine
from .rows import Literature

HZ = 2 * np.pi


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, *axes, which: str = "major") -> Path:
    """Grid the axes, write the figure to ``path`` and free it."""
    for a in axes:
        a.grid(alpha=0.3, which=which)
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def _printed(lit: Literature, key: str) -> tuple:
    """The printed entries of the first row of ``key``."""
    return next(r.printed.values for r in lit.rows if r.key == key)


def loop_figures(lit: Literature, out: Path) -> list[tuple[Path, str]]:
    from ...amb.analysis.analysis_plots import campbell_plot, nyquist
    from ...amb.analysis.analyze import analyze, loop_from_run

    s = lit.settings
    loop, _, desc = loop_from_run(lit.folder / s["run"])
    res = analyze(loop, [0.0, desc["settings"].max_speed], sensor_error=s["sensor_error"], settings=desc["settings"])
    (up,), (down,) = _printed(lit, "gain_increase"), _printed(lit, "gain_drop")
    lo, hi = res["speeds"]["0"]["gain_range_sensor_error"]
    files = [
        (
            nyquist(
                res,
                "0",
                out / "lantto_fig29.png",
                [
                    (complex(-1 / up), "kD", f"printed gain limits {down:g}, {up:g}"),
                    (complex(-1 / down), "kD", ""),
                    (complex(-1 / hi), "rx", f"state space {lo:.3f}, {hi:.3f}"),
                    (complex(-1 / lo), "rx", ""),
                ],
            ),
            "Lantto (1999) Fig 29: the numerical ranges of the Eq 34 loop at rest, 10 % sensor error; a common "
            "gain k puts -1 into the ranges where -1/k lies in them: the printed gain limits and ours (state space).",
        )
    ]
    (f_crit,), (f_back,) = _printed(lit, "unsupported_critical_speed_hz"), _printed(lit, "backward_critical_speed_hz")
    files.append(
        (
            campbell_plot(
                res,
                out / "lantto_campbell.png",
                [
                    (f_crit, f_crit, f"printed {f_crit:g} Hz (Eq 11)"),
                    (f_back, f_back, f"printed backward {f_back:g} Hz"),
                ],
            ),
            "Campbell diagram of the Lantto machine with the printed critical speeds (green): the unsupported "
            "bending critical speed of Eq 11 and the backward critical speed of Sec 4.3.",
        )
    )
    files.append(_psat(lit, loop, out / "lantto_fig34_psat.png"))
    files.append(_schedule(lit, loop, out / "lantto_fig41_schedule.png"))
    return files


def _psat(lit: Literature, loop, path: Path) -> tuple[Path, str]:
    """Eq 36's p_sat over frequency (:func:`large_signal.saturating_vibration`)."""
    from ....components.analysis.large_signal import saturating_vibration

    plt = _plt()
    a = loop.actuator
    f = np.geomspace(10.0, 1000.0, 600)
    p_sat = saturating_vibration(loop, f)
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    ax.loglog(f, p_sat * 1e6)
    ax.set(
        xlabel="frequency [Hz]",
        ylabel="p_sat [um]",
        title=f"Eq 36: the vibration that saturates the amplifier ({a.V_max:g} V)",
    )
    _save(fig, path, ax, which="both")
    i = int(np.argmin(np.abs(f - 350.0)))
    return path, (
        f"Lantto (1999) Fig 34, left: the largest vibration at both rotor ends that does not saturate the amplifier "
        f'(Eq 36); ours {p_sat[i] * 1e6:.1f} um at 350 Hz, where the text reads "only a couple of micrometers".'
    )


def _schedule(lit: Literature, loop, path: Path) -> tuple[Path, str]:
    from .amb_machine import compensation_margins

    plt = _plt()
    f, bands = compensation_margins(lit, loop)
    fig, ax = plt.subplots(figsize=(9, 4.5), constrained_layout=True)
    for (lo, hi), label, margin in bands:
        (line,) = ax.plot(f, margin, label=label)
        ax.axvspan(lo, hi, color=line.get_color(), alpha=0.12)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(
        xlabel="speed [Hz]",
        ylabel="robust-stability margin",
        ylim=(-0.1, 0.1),
        title="Eq 43 with phi(K_in): positive where the compensation converges robustly; shaded: the text's bands",
    )
    ax.legend(fontsize=8)
    _save(fig, path, ax)
    return path, (
        "Lantto (1999) Fig 41 as a margin over speed: the least value of Re((l/b + 1) conj(k_unb)) - |k_unb|^2/2 over "
        "the numerical ranges l (10 % sensor error) and the uncertainty region b of Fig A4, for the schedule's three "
        "k_unb; the speed bands the text gives each of them shaded."
    )


def saturation_figures(lit: Literature, out: Path) -> list[tuple[Path, str]]:
    """Fig 33 and Fig 35 of Lantto (1999): the shipped run files co-simulated (native FMUs, the
    twins of the pythonfmu ones), the recordings drawn as the thesis draws its measurements."""
    import dataclasses
    import tempfile

    from ...amb.runtime.threshold import staircase_threshold
    from ...engine.config.runfile import read_run
    from ..runs import run_case

    plt = _plt()
    s33, s35 = lit.settings["fig33"], lit.settings["fig35"]
    signals = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in [*s33["runs"], *s35["runs"]]:
            cfg = dataclasses.replace(read_run(lit.folder / name), native=True)
            signals[name] = run_case(cfg, Path(tmp) / "run.mcap")[1]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for name, ls in zip(s33["runs"], (":", "-")):
        rot, act = signals[name]["/rotor"], signals[name]["/actuator"]
        a1.plot(rot["t"] * 1e3, rot["p_1x"] * 1e6, ls, color="k", label=name)
        a2.plot(act["t"] * 1e3, act["i_up_1x"], ls, color="k")
    a1.set(ylabel="1-end x position [um]", title="Lantto (1999) Fig 33: 75 V, +50 % gain, the 1-end hammered")
    a2.set(xlabel="t [ms]", ylabel="1-end x UP coil current [A]")
    a1.legend(fontsize=8)
    p33 = _save(fig, out / "lantto_fig33.png", a1, a2)
    fig, axes = plt.subplots(len(s35["runs"]), 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    printed = _printed(lit, "fig35_thresholds")
    for ax, name, text_level in zip(np.atleast_1d(axes), s35["runs"], printed):
        rot = signals[name]["/rotor"]
        p = {k: v for k, v in rot.items() if k.startswith("p_")}
        ax.plot(rot["t"], np.max(np.abs(np.vstack(list(p.values()))), axis=0) * 1e6, "k", lw=0.6)
        ax.set(ylabel="largest |p| [um]", yscale="log", title=name)
        lv = ax.twinx()
        k = np.arange(len(s35["levels"]))
        lv.step(s35["start"] + k * s35["dwell"], s35["levels"], where="post", color="tab:blue")
        ours = staircase_threshold(rot["t"], p, s35["start"], s35["dwell"], list(s35["levels"]))
        lv.axhline(text_level, color="tab:red", ls="--", lw=0.8, label=f"measured (Lantto) {text_level:g}")
        if ours is not None:
            lv.axhline(ours, color="tab:blue", ls=":", lw=0.8, label=f"ours: lost on the stair {ours:g}")
        lv.set_ylabel("saturation level a_rel", color="tab:blue")
        lv.legend(fontsize=7, loc="lower right")
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    p35 = _save(fig, out / "lantto_fig35.png", *np.atleast_1d(axes))
    return [
        (
            p33,
            "Lantto (1999) Fig 33 co-simulated: V_max 75 V, the loop gain +50 %, the medium and the large hammer at "
            "the 1-end (the run files fig33_medium.toml and fig33_large.toml): the medium one recovers, the large one "
            "reaches the retainer and then the stator poles, where the run stops.",
        ),
        (
            p35,
            "Lantto (1999) Fig 35 co-simulated: the 500 Hz disturbance raised a stair of 0.25 every 0.15 s (blue) on "
            "both X channels and on the 1-end only, the largest rotor displacement (black); the level at which the "
            "thesis measured the loss of stability (red) and the stair on which ours is lost.",
        ),
    ]


def actuator_figures(lit: Literature, out: Path) -> list[tuple[Path, str]]:
    from ...amb.analysis.analyze import loop_from_run
    from ...amb.analysis.describe import describe, fig32_plot

    loop, _, _ = loop_from_run(lit.folder / lit.settings["run"])
    res = describe(loop.actuator, [150.0, 75.0], loop, lit.settings["sensor_error"])
    return [
        (
            fig32_plot(res, out / "lantto_fig32.png"),
            "Lantto (1999) Fig 32: the numerical ranges (10 % sensor error) scaled by g_rel(a, w) of the machine's "
            "actuator at 150 V and 75 V; red: the range that reaches -1 first, at the gain printed beside it.",
        )
    ]


def pole_placement_figures(lit: Literature, out: Path) -> list[tuple[Path, str]]:
    """Ackermann Fig 6: with k1, k2 of the first design kept, the (k3, k4) that put an eigenvalue of the
    sampled crane loop on the circle |z - v| = r of Fig 2 (``fig6_circle``), for each load."""
    from ....components.plants.lti_plant import LtiPlant
    from ..design import plant_model

    plt = _plt()
    m = machine(lit.folder)
    T, loads, designs = m.section("design")["sample_period"], m.section("benchmark")["loads"], m.section("designs")
    v0, r = lit.settings["fig6_circle"]["centre"], lit.settings["fig6_circle"]["radius"]
    k12 = np.array(designs["first"][:2])
    fig, ax = plt.subplots(figsize=(8, 6), constrained_layout=True)
    sampled = {}
    for load in loads:
        Ad, Bd = LtiPlant(plant_model(m, m_L=load)).zoh(T)  # the crane FMU's own exact step
        sampled[load] = (Ad, Bd[:, 0])

        def v(z: complex, Ad=Ad, b=Bd[:, 0]) -> np.ndarray:  # (zI - A)^-1 b: 1 + k' v(z) = 0 at an eigenvalue z
            return np.linalg.solve(z * np.eye(4) - Ad, b)

        pts = []
        for th in np.linspace(1e-3, np.pi - 1e-3, 400):
            x = v(v0 + r * np.exp(1j * th))
            rhs = -(1.0 + k12 @ x[:2])
            pts.append(np.linalg.solve([[x[2].real, x[3].real], [x[2].imag, x[3].imag]], [rhs.real, rhs.imag]))
        (line,) = ax.plot(*np.array(pts).T, label=f"m_L = {load:g} kg: an eigenvalue on |z - {v0:g}| = {r:g}")
        k3 = np.array([-2e4, 2e4])
        for z in (v0 - r, v0 + r):  # the real crossings: a line each
            x = v(z).real
            ax.plot(k3, (-(1.0 + k12 @ x[:2]) - x[2] * k3) / x[3], color=line.get_color(), ls=":", lw=0.8)
    for name in ("first", "second"):
        k = np.array(designs[name])
        rel = [np.abs(np.linalg.eigvals(Ad - np.outer(b, k)) - v0).max() / r for Ad, b in sampled.values()]
        label = f"the text's {name} design ({k[2]:g}, {k[3]:g}): largest |z - {v0:g}| / {r:g} "
        ax.plot(k[2], k[3], "D", ms=8, label=label + ", ".join(f"{x:.2f}" for x in rel))
    ax.set(xlabel="k3", ylabel="k4", xlim=(-2000, 12000), ylim=(-6000, 6000), title="Ackermann (1979) Fig 6")
    ax.legend(fontsize=7)
    path = _save(fig, out / "ackermann_fig6.png", ax)
    return [
        dc_servo_figure(lit, out),
        (
            path,
            f"Ackermann (1979) Fig 6: k1, k2 of the first design kept, the gains k3, k4 that put an eigenvalue of the "
            f"sampled crane loop (T = pi/8) on Fig 2's circle |z - {v0:g}| = {r:g} (solid; dotted: its real crossings "
            f"{v0 - r:g} and {v0 + r:g}) for the loads {', '.join(f'{x:g}' for x in loads)} kg, and the text's two "
            "designs with their largest eigenvalue distance from the centre over r at each load (below 1: inside).",
        ),
    ]


def dc_servo_figure(lit: Literature, out: Path) -> tuple[Path, str]:
    """Ackermann Fig 5: k1 = 1 and the DC servo at the machine's load c, the (k2, k3) of boundary A
    (the complex pair at damping 1/sqrt 2, the real pole at q = 1 / (2 sigma^2) keeping p0 = k1 = 1)
    and boundary B (a double real pole tau, q = 1 / tau^2), from k' = p' E (Eq 41)."""
    from ....components.controllers.pole_placement import gains as placed
    from ...studies.ackermann import dc_servo

    plt = _plt()
    d = dc_servo(machine(lit.folder))
    E = np.array(d["E"])

    def gains(roots) -> np.ndarray:  # k' = p' E of the monic polynomial with these roots
        return placed(E, np.real(np.poly(roots)))

    fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
    sig = -np.geomspace(0.25, 3.0, 300)
    A = np.array([gains([x * (1 + 1j), x * (1 - 1j), -1 / (2 * x * x)]) for x in sig])
    B = np.array([gains([x, x, -1 / (x * x)]) for x in sig])
    ax.plot(A[:, 1], A[:, 2], label="A: a complex pair at damping 1/sqrt 2")
    ax.plot(B[:, 1], B[:, 2], label="B: a double real pole")
    fast = gains([-(1 + 1j) / np.sqrt(2), -(1 - 1j) / np.sqrt(2), -1.0])  # every pole at |s| = 1: q = 1
    ax.plot(fast[1], fast[2], "ko", label=f"A with q = 1 (largest bandwidth): ({fast[1]:.3f}, {fast[2]:.3f})")
    k = d["k"]
    ax.plot(k[1], k[2], "k^", ms=9, label=f"the text's first choice ({k[1]:g}, {k[2]:g})")
    ax.set(
        xlabel="k2 (tachometer)", ylabel="k3 (amperemeter)", xlim=(-1, 4), ylim=(-3, 2), title="Ackermann (1979) Fig 5"
    )
    ax.legend(fontsize=8)
    path = _save(fig, out / "ackermann_fig5.png", ax)
    return path, (
        f"Ackermann (1979) Fig 5: the DC servo at c = {d['c']:g} with k1 = 1, the gains k2, k3 on boundaries A and B of "
        "Eq 39-41 (k' = p' E), the point of largest bandwidth and the text's first choice."
    )


def lmi_servo_figures(lit: Literature, out: Path) -> list[tuple[Path, str]]:
    """Kim, Jung, Yang (2000) Fig 4: T (r1 -> y1) and S (an output disturbance w1 -> y1) of the
    integral servo u = F x + G v, v' = r - y (Eq 20-21), with the machine's design (servo.toml) at
    every vertex of Table 2's polytope."""
    from ....components.voltage_amb import VoltageAmbModel

    plt = _plt()
    m = machine(lit.folder)
    plant = VoltageAmbModel.from_dict(m.load("plant"))
    servo = m.load("servo")
    K = np.hstack([np.array(servo["F"]), np.array(servo["G"])])
    unc = m.section("uncertainty")
    f = np.geomspace(0.1, 1000.0, 500)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    peaks = []
    for rpm in unc["speed_rpm"]:
        for R in unc["R"]:
            for M in unc["M"]:
                A, B, C = plant.state_space(rpm * 2 * np.pi / 60, R, M)
                Aa, Ba = plant.servo(rpm * 2 * np.pi / 60, R, M)
                Acl = Aa + Ba @ K
                Cy = np.hstack([C, np.zeros((4, 4))])
                Bin = np.vstack([np.zeros((12, 4)), np.eye(4)])  # r, and -w, enter v' = r - y
                H = np.stack([Cy @ np.linalg.solve(2j * np.pi * x * np.eye(16) - Acl, Bin) for x in f])
                T, S = np.abs(H[:, 0, 0]), np.abs(1.0 - H[:, 0, 0])  # y = w + C x: S = 1 - (r -> y)
                peaks.append(S.max())
                a1.loglog(f, T, lw=0.8)
                a2.loglog(f, S, lw=0.8, label=f"{rpm:g} 1/min, R {R:g}, M {M:g}")
    (gamma,) = _printed(lit, "certified_gamma")
    a2.axhline(gamma, color="k", ls="--", lw=0.8, label=f"the paper's gamma {gamma:g}")
    a1.set(ylabel="|T r1 -> y1|", title="Kim, Jung, Yang (2000) Fig 4, our LMI design at the 8 vertices")
    a2.set(xlabel="frequency [Hz]", ylabel="|S w1 -> y1|")
    a2.legend(fontsize=6, ncol=2)
    path = _save(fig, out / "mbc500_fig4.png", a1, a2, which="both")
    return [
        (
            path,
            "Kim, Jung, Yang (2000) Fig 4 with our LMI servo (servo.toml, `design-servo`): the reference and the "
            f"output-disturbance responses of gap 1 at every vertex of Table 2; the peaks of |S| {min(peaks):.2f}-"
            f"{max(peaks):.2f}, below the paper's gamma (dashed).",
        )
    ]


FIGURES: dict[str, Callable[[Literature, Path], list[tuple[Path, str]]]] = {
    "loop": loop_figures,
    "saturation": saturation_figures,
    "actuator": actuator_figures,
    "pole_placement": pole_placement_figures,
    "lmi_servo": lmi_servo_figures,
}
