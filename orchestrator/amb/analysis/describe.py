"""``amb-cosim describe``: describing functions of the saturating actuator (Fig 9, Fig 10).

Fig 9: g_rel(a, w) for 50 ... 300 Hz as the reference amplitude grows, for each V_max, in the
complex plane with sector lines every 10 deg. Fig 10: g_relA for a small signal (0.2 A) versus
frequency at saturation levels a_rel of the 500 Hz disturbance, and at 75 Hz versus amplitude.
Also the force bandwidth (Eq 4) and the static load capacity (one magnet at i_max, nominal gap),
the two dynamic-inductance models side by side (falling L(i) and constant L_dyn0, their Eq 4
bandwidths; for the Lantto machine Eq 4's 177 Hz needs the first and Fig 33's outcome the
second, see docs/explanation/saturation.md; :func:`inductance_models`),
and, for a loop, the large-signal verdict of Sec 3.5 / Fig 32 (components.analysis.large_signal):
the common gain factor (relative to the nominal Eq 3 loop) at which the numerical ranges scaled
by g_rel(a, w) reach -1, searched over a fine grid of Fig 32's frequency span and of amplitudes up
to 4 i_max, against the small-signal limit.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np

from ....components.actuator import Actuator, ActuatorParams
from ....components.analysis.describing import relative_response

FIG9_FREQS = [50, 75, 100, 150, 200, 250, 300]  # [Hz]
FIG9_AMPS = [0.05, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0, 50.0]
FIG10_LEVELS = [0.0, 1.0, 1.25, 1.5, 2.0, 3.0]
FIG10_FREQS = [20, 40, 75, 100, 150, 200, 300]
#: the large-signal search: Fig 32's frequency span, 61 points; amplitudes 0.02 .. 4 i_max, 81 points
SEARCH_FREQS = np.geomspace(FIG9_FREQS[0], FIG9_FREQS[-1], 61)  # [Hz]
SEARCH_AMPS = np.geomspace(0.02, 4.0, 81)  # [-] times i_max


def describe(params: ActuatorParams, vmax: list[float], loop=None, sensor_error: float = 0.0) -> dict:
    """Describing-function tables; with a :class:`LinearLoop`, also the large-signal verdict (Fig 32),
    searched over :data:`SEARCH_FREQS` x :data:`SEARCH_AMPS` (``sensor_error``: the ranges' hull over
    the sensor-sensitivity vertices, as Lantto's Fig 29 and 32)."""
    act = Actuator(params)
    out = {
        "force_bandwidth_hz": act.force_bandwidth(),
        "inductance": inductance_models(params),
        "static_load_capacity_n": act.coil_force(params.i_max, act.s0)[0],
        "linearization": dict(zip(("h_f", "c"), map(float, act.linearization()))),
        "fig9": {},
        "fig10_small": {},
        "fig10_75hz": {},
    }
    # every response in one run of the coil bank: Fig 9 for each V_max, Fig 10
    resp = _responses(
        params,
        [(f, a, 0.0, V) for V in vmax for f in FIG9_FREQS for a in FIG9_AMPS]
        + [(f, 0.2, lvl, params.V_max) for lvl in FIG10_LEVELS for f in FIG10_FREQS]
        + [(75.0, a, lvl, params.V_max) for lvl in FIG10_LEVELS for a in FIG9_AMPS[:12]],
    )
    for V in vmax:
        out["fig9"][f"{V:g}"] = {f"{f}": [resp[(f, a, 0.0, V)][0] for a in FIG9_AMPS] for f in FIG9_FREQS}
    if loop is not None:
        from ....components.analysis.large_signal import limit_cycle_search, small_signal_limit

        k_ss = small_signal_limit(loop, 0.0, list(SEARCH_FREQS), sensor_error=sensor_error)
        out["large_signal"] = {"small_signal_gain_limit": k_ss, "sensor_error": sensor_error, "vmax": {}}
        for V in out["fig9"]:
            found = limit_cycle_search(params, loop, float(V), SEARCH_FREQS, SEARCH_AMPS * params.i_max, sensor_error)
            found["g_rel"] = _cplx(found["g_rel"])
            # first: by more than the 1 % the describing function's small-amplitude end is off its linear limit
            found["limit_cycle_before_small_signal_instability"] = bool(found["limit_cycle_gain"] < 0.99 * k_ss)
            out["large_signal"]["vmax"][V] = found
        out["_loop"] = loop
    for lvl in FIG10_LEVELS:
        out["fig10_small"][f"{lvl:g}"] = [resp[(f, 0.2, lvl, params.V_max)][1] for f in FIG10_FREQS]
        out["fig10_75hz"][f"{lvl:g}"] = [resp[(75.0, a, lvl, params.V_max)][1] for a in FIG9_AMPS[:12]]
    return out


def _responses(params: ActuatorParams, wanted: list[tuple[float, float, float, float]]) -> dict:
    """{(f [Hz], a [A], a_rel, V_max [V]): (g_rel, g_relA)} of the describing function, all in
    one :func:`relative_response`."""
    rows = list(dict.fromkeys(wanted))
    f, a, rel, V = (np.array(c, float) for c in zip(*rows))
    g_rel, g_rel_a = relative_response(params, a, f, rel, vmax=V)
    return {row: (complex(x), complex(y)) for row, x, y in zip(rows, g_rel, g_rel_a)}


def inductance_models(params: ActuatorParams) -> dict:
    """The two dynamic-inductance models side by side (the conflict of Eq 4 and Fig 33): the Eq 4
    force bandwidth [Hz] with the falling L(i) and with the constant L_dyn0, the constant
    inductance [H] that has the falling one's bandwidth, and L(i) [H] over 0 .. i_max [A]."""
    falling = Actuator(dataclasses.replace(params, variable_inductance=True))
    const = Actuator(dataclasses.replace(params, variable_inductance=False))
    i = np.linspace(0.0, params.i_max, 101)
    f_falling = falling.force_bandwidth()
    return {
        "bandwidth_falling_hz": f_falling,
        "bandwidth_constant_hz": const.force_bandwidth(),
        "constant_for_falling_bandwidth_h": 2.0 * params.V_max / (2 * np.pi * f_falling * params.i_fmax),
        "i_fmax_a": params.i_fmax,
        "current_a": i.tolist(),
        "L_h": [falling.inductance(x) for x in i],
        "L0_h": params.L,
        "variable_inductance": bool(params.variable_inductance),
    }


def _cplx(z) -> dict:
    return {
        "re": float(np.real(z)),
        "im": float(np.imag(z)),
        "abs": float(abs(z)),
        "deg": float(np.degrees(np.angle(z))),
    }


def write(res: dict, out: Path, csv_path: Path | None, json_path: Path | None) -> list[Path]:
    """The pictures of :func:`describe`'s results into ``out`` (and the CSV / JSON files where
    given); returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    files = (
        _fig9(res, out, plt)
        + _fig10(res, out, plt)
        + _inductance(res, out, plt)
        + _fig32(res, out / "large_signal_fig32.png", plt)
    )
    if csv_path:
        files += _csv(res, csv_path)
    if json_path:
        files += _json(res, json_path)
    return files


def _fig9(res: dict, out: Path, plt) -> list[Path]:
    """Fig 9: g_rel(a, w) per supply voltage."""
    files = []
    vm = list(res["fig9"])
    fig, axes = plt.subplots(1, len(vm), figsize=(6 * len(vm), 5.5), constrained_layout=True, squeeze=False)
    for ax, V in zip(axes[0], vm):
        for f, g in res["fig9"][V].items():
            g = np.array(g)
            ax.plot(g.real, g.imag, "o-", ms=3, label=f"{f} Hz")
        for deg in range(-90, 1, 10):
            ax.plot([0, 1.2 * np.cos(np.radians(deg))], [0, 1.2 * np.sin(np.radians(deg))], color="0.8", lw=0.6)
        ax.set(
            aspect="equal",
            xlim=(-0.1, 1.15),
            ylim=(-1.0, 0.15),
            xlabel="Re g_rel",
            ylabel="Im g_rel",
            title=f"g_rel(a, w), V_max = {V} V (sector lines every 10 deg)",
        )
        ax.legend(fontsize=7)
    files.append(out / "describing_fig9.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def _fig10(res: dict, out: Path, plt) -> list[Path]:
    """Fig 10: g_relA at small signal and at 75 Hz over the amplitude."""
    files = []
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5.5), constrained_layout=True)
    for lvl, g in res["fig10_small"].items():
        g = np.array(g)
        a1.plot(g.real, g.imag, "o-", ms=3, label=f"a_rel = {lvl}")
    for lvl, g in res["fig10_75hz"].items():
        g = np.array(g)
        a2.plot(g.real, g.imag, "o-", ms=3, label=f"a_rel = {lvl}")
    th = np.linspace(-np.pi, 0, 100)
    for a in (a1, a2):
        a.plot(0.5 + 0.5 * np.cos(th), 0.5 * np.sin(th), "k:", lw=0.8, label="first-order low-pass locus")
        a.set(aspect="equal", xlabel="Re g_relA", ylabel="Im g_relA")
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    a1.set_title(f"small signal (0.2 A), {', '.join(map(str, FIG10_FREQS))} Hz")
    a2.set_title("75 Hz, amplitude increasing")
    files.append(out / "describing_fig10.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def _inductance(res: dict, out: Path, plt) -> list[Path]:
    """The two dynamic-inductance models and their Eq 4 force bandwidths."""
    files = []
    ind = res["inductance"]
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    i, L = np.array(ind["current_a"]), np.array(ind["L_h"]) * 1e3
    ax.plot(i, L, label=f"falling L(i): Eq 4 {ind['bandwidth_falling_hz']:.1f} Hz")
    ax.axhline(
        ind["L0_h"] * 1e3, ls="--", c="tab:red", label=f"constant L_dyn0: Eq 4 {ind['bandwidth_constant_hz']:.1f} Hz"
    )
    ax.axhline(
        ind["constant_for_falling_bandwidth_h"] * 1e3,
        ls=":",
        c="k",
        label=f"constant with the falling one's Eq 4 bandwidth ({ind['constant_for_falling_bandwidth_h'] * 1e3:.1f} mH)",
    )
    ax.axvline(ind["i_fmax_a"], c="0.6", lw=0.8)
    ax.annotate("i_fmax (Eq 4 integrates to here)", (ind["i_fmax_a"], L.min()), fontsize=7, rotation=90, va="bottom")
    ax.set(
        xlabel="coil current [A]",
        ylabel="dynamic inductance [mH]",
        title="the two dynamic-inductance models and their Eq 4 force bandwidths",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    files.append(out / "describing_inductance.png")
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def fig32_plot(res: dict, path: Path) -> Path:
    """Fig 32 of a :func:`describe` result with a loop, written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return _fig32(res, path, plt)[0]


def _fig32(res: dict, path: Path, plt) -> list[Path]:
    """Fig 32: the loop's numerical ranges scaled by g_rel (where the loop is known)."""
    files = []
    if "_loop" not in res:
        return []
    vm = list(res["fig9"])
    from ....components.analysis.margins import sensor_vertices
    from ....components.analysis.numerical_range import symmetric_hull

    loop = res["_loop"]
    ls = res["large_signal"]

    def ranges(f_hz) -> np.ndarray:  # boundary points of the ranges' hull at these frequencies
        w = 2 * np.pi * np.asarray(f_hz, float)
        return symmetric_hull(
            np.stack([loop.open_loop(0.0, w, "input", K_out=K) for K in sensor_vertices(ls["sensor_error"])]), 180
        )[1]

    pts = ranges(FIG9_FREQS)
    fig, axes = plt.subplots(1, len(vm), figsize=(6 * len(vm), 5.5), constrained_layout=True, squeeze=False)
    cmap = plt.get_cmap("viridis")
    from matplotlib.collections import PolyCollection

    for ax, V in zip(axes[0], vm):
        for i, f in enumerate(FIG9_FREQS):
            z = pts[i][None, :] * np.asarray(res["fig9"][V][f"{f}"])[:, None]  # one range per amplitude
            color = cmap(i / len(FIG9_FREQS))
            ax.add_collection(PolyCollection(np.stack([z.real, z.imag], -1), facecolors=color, alpha=0.15, lw=0))
            ax.plot([], [], "s", color=color, label=f"{f} Hz")
        ax.plot([-1], [0], "r+", ms=14)
        found = ls["vmax"][V]
        if np.isfinite(found["limit_cycle_gain"]):  # the range that reaches -1 first, at that gain
            g = complex(found["g_rel"]["re"], found["g_rel"]["im"])
            z = ranges([found["at_frequency_hz"]])[0] * g * found["limit_cycle_gain"]
            ax.fill(z.real, z.imag, fc="none", ec="tab:red", lw=1.2)
            ax.plot(
                [],
                [],
                color="tab:red",
                label=f"x {found['limit_cycle_gain']:.2f}: {found['at_frequency_hz']:.0f} Hz, {found['at_amplitude_a']:.2g} A",
            )
        ax.set(
            xlim=(-2.5, 0.5),
            ylim=(-1.5, 1.5),
            aspect="equal",
            xlabel="Re",
            ylabel="Im",
            title=f"V_max {V} V: ranges scaled by g_rel(a, w); limit cycle from gain {found['limit_cycle_gain']:.2f}\n"
            f"(small-signal limit {ls['small_signal_gain_limit']:.2f})",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    files.append(path)
    fig.savefig(files[-1], dpi=110)
    plt.close(fig)
    return files


def _csv(res: dict, csv_path: Path) -> list[Path]:
    """The g_rel table as CSV."""
    files = []
    with open(csv_path, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["V_max", "frequency_hz", "amplitude_a", "g_rel_re", "g_rel_im", "g_rel_abs", "g_rel_deg"])
        for V, tab in res["fig9"].items():
            for f, g in tab.items():
                for a, z in zip(FIG9_AMPS, g):
                    c = _cplx(z)
                    wr.writerow([V, f, a, c["re"], c["im"], c["abs"], c["deg"]])
    files.append(Path(csv_path))
    return files


def _json(res: dict, json_path: Path) -> list[Path]:
    """Force bandwidth, load capacity, the large-signal figures and the g_rel tables as JSON."""
    files = []
    js = {
        k: res[k]
        for k in ("force_bandwidth_hz", "static_load_capacity_n", "linearization", "large_signal", "inductance")
        if k in res
    }
    js["amplitudes_a"] = FIG9_AMPS
    js["g_rel"] = {V: {f: [_cplx(z) for z in g] for f, g in tab.items()} for V, tab in res["fig9"].items()}
    js["g_relA_small_signal"] = {
        lvl: {str(f): _cplx(z) for f, z in zip(FIG10_FREQS, g)} for lvl, g in res["fig10_small"].items()
    }
    Path(json_path).write_text(json.dumps(js, indent=1))
    files.append(Path(json_path))
    return files
