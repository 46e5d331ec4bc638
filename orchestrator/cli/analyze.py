"""Analyses of the AMB loop and rotor: ``analyze``, ``sensitivity``, ``rotor-fem``, ``describe``, ``sync``
and ``balance``."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ...models import SHIPPED, machine
from ..engine.errors import UserError
from ..engine.work_limits import SHAFT_ELEMENTS
from .common import external, swaps


def _analyze(a) -> int:
    from ..amb.analysis import analysis_plots as ap
    from ..amb.analysis.analyze import analyze, format_table, loop_from_run, public

    try:
        loop, gain, desc = loop_from_run(
            a.run, fmi=a.fmi, swap=swaps(a.swap), external_fmus=a.allow_external_fmus, at=a.at
        )
    except ValueError as e:
        raise UserError(f"analyze: {e}") from None
    speeds = _speeds(a.speeds) if a.speeds else sorted({0.0, desc["max_speed"]})
    res = analyze(loop, speeds, gain=gain, settings=desc["settings"])
    print(format_table(res, desc, loop))
    out = Path(a.output)
    out.mkdir(parents=True, exist_ok=True)
    figs = [ap.nyquist(res, k, out / f"nyquist_{k}Hz.png") for k in res["speeds"]]
    if desc["settings"].bending_band is not None:  # (the structured ranges of a rotationally symmetric loop)
        figs += [
            ap.bending_nyquist(res, k, out / f"nyquist_bending_{k}Hz.png")
            for k, r in res["speeds"].items()
            if r["_bending"][1] is not None
        ]
    figs += [
        ap.campbell_plot(res, out / "campbell.png"),
        ap.sensitivity_plot(res, loop, out / "sensitivity.png"),
        ap.bode_plot(res, loop, out / "bode.png"),
        ap.per_end_plot(res, out / "per_end_gains.png"),
    ]
    print("figures          " + ", ".join(str(f) for f in figs))
    if a.json:
        d = {k: v for k, v in desc.items() if k != "settings"}
        Path(a.json).write_text(json.dumps({"description": d, **public(res)}, indent=1))
        print(f"results          {a.json}")
    return 0 if all(s["stable"] for s in res["speeds"].values()) else 1


def _speeds(text: str) -> list[float]:
    try:
        speeds = [float(x) for x in text.split(",")]
        if not all(math.isfinite(x) and x >= 0 for x in speeds):
            raise ValueError
    except ValueError:
        raise UserError(f"--speeds takes comma-separated finite speeds >= 0 Hz, got {text!r}") from None
    return speeds


def _sensitivity(a) -> int:
    from ..amb.analysis import analysis_plots as ap
    from ..amb.analysis import sensitivity_measure as sm
    from ..amb.analysis.analyze import loop_from_run

    if not (a.amplitude is None or (math.isfinite(a.amplitude) and a.amplitude > 0)):
        raise UserError(f"--amplitude must be a positive number, got {a.amplitude!r}")
    loop, gain, desc = loop_from_run(a.run, at=a.at)
    speeds = _speeds(a.speeds) if a.speeds else sorted({0.0, desc["max_speed"]})
    band = (10.0, 2000.0)
    ms = sm.measure(a.run, speeds, cut=a.cut, amplitude=a.amplitude, band=band)
    rows = sm.report(ms, loop, gain, a.cut, band)
    print(sm.format_report(rows, a.cut))
    out = Path(a.output)
    out.mkdir(parents=True, exist_ok=True)
    table = sm.write_table(ms, out / f"sensitivity_{a.cut}.csv")
    fig = ap.measured_sensitivity_plot(ms, loop, gain, a.cut, out / f"sensitivity_{a.cut}.png")
    print(f"table            {table}\nfigure           {fig}")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
        print(f"results          {a.json}")
    return 0


def _rotor_fem(a) -> int:
    from ..amb.analysis.rotor_fem import format_figures, rotor_fem

    fig = rotor_fem(
        a.shaft,
        a.output,
        bending=a.modes,
        like=a.like,
        speed_hz=a.speed,
        residual=a.residual,
        max_elements=a.max_elements,
    )
    print(format_figures(fig))
    if a.json:
        Path(a.json).write_text(json.dumps(fig, indent=1))
        print(f"results          {a.json}")
    return 0


def _describe(a) -> int:
    import numpy as np

    from ..amb.analysis.describe import describe, write

    try:
        vmax = [float(x) for x in a.vmax.split(",")]
    except ValueError:
        raise UserError(f"--vmax takes comma-separated voltages, got {a.vmax!r}") from None
    if not all(math.isfinite(v) and v > 0 for v in vmax):
        raise UserError(f"--vmax voltages must be positive finite numbers, got {a.vmax!r}")
    if not 0.0 <= a.sensor_error < 1.0:  # (checked before the system's FMUs are loaded)
        raise UserError(f"--sensor-error is a fraction in [0, 1), got {a.sensor_error}")
    from ..amb.analysis.analyze import loop_from_run

    loop, _, _ = loop_from_run(a.system, external_fmus=a.allow_external_fmus)
    res = describe(loop.actuator, vmax, loop, a.sensor_error)
    print(f"force bandwidth (Eq 4)   {res['force_bandwidth_hz']:.1f} Hz")
    print(f"static load capacity     {res['static_load_capacity_n']:.0f} N (one magnet at i_max, nominal gap)")
    print(
        f"zero-load linearization  h_f = {res['linearization']['h_f']:.1f} N/A, c = {res['linearization']['c']:.3g} N/m"
    )
    ind = res["inductance"]
    print(
        f"inductance models        Eq 4 with the falling L(i) {ind['bandwidth_falling_hz']:.1f} Hz, with a constant "
        f"L_dyn0 = {ind['L0_h'] * 1e3:g} mH {ind['bandwidth_constant_hz']:.1f} Hz (this system: "
        f"{'falling' if ind['variable_inductance'] else 'constant'}); a constant "
        f"{ind['constant_for_falling_bandwidth_h'] * 1e3:.1f} mH has the falling one's bandwidth"
    )
    from ..amb.analysis.describe import FIG9_AMPS

    k3 = FIG9_AMPS.index(3.0)
    for V, tab in res["fig9"].items():
        g = np.array(tab["300"])[k3]
        print(f"V_max {V:>5} V: g_rel at 300 Hz, 3 A: |g| {abs(g):.2f}, phase {np.degrees(np.angle(g)):.1f} deg")
    ls = res["large_signal"]
    sensors = f", {ls['sensor_error']:.0%} sensor error" if ls["sensor_error"] else ""
    print(
        f"large signal (Fig 32{sensors}): small-signal gain limit {ls['small_signal_gain_limit']:.2f} x the Eq 3 loop"
    )
    for V, d in ls["vmax"].items():
        verdict = (
            "limit cycle possible first"
            if d["limit_cycle_before_small_signal_instability"]
            else "small-signal limit comes first"
        )
        print(
            f"  V_max {V:>5} V: limit-cycle gain {d['limit_cycle_gain']:.2f} ({d['at_frequency_hz']:.0f} Hz, "
            f"{d['at_amplitude_a']:.2g} A) -> {verdict}"
        )
    files = write(res, Path(a.output), a.csv, a.json)
    print("wrote            " + ", ".join(map(str, files)))
    return 0


def _sync(a) -> int:
    from ..amb.analysis.unbalance import write_sync

    files = write_sync([Path(m) for m in a.mcap], Path(a.output), Path(a.csv) if a.csv else None)
    print("wrote            " + ", ".join(map(str, files)))
    return 0


def _balance(a) -> int:
    from ..amb.analysis.unbalance import balance, recorded_machine

    mcaps = [Path(x) for x in a.mcap]
    m = machine(a.machine) if a.machine else recorded_machine(mcaps[0])
    d = balance(mcaps, m, a.from_hz, a.to_hz, a.noise, a.modes, skip=a.skip)
    print(
        f"balancing from {d['speeds']} windows of {d['recordings']} recording(s) ({d['from_hz']:g}-{d['to_hz']:g} Hz, "
        f"{d['modes']} modes, sensor noise {a.noise * 1e6:g} um, position stiffness {d['position_stiffness']:.3g} N/m; "
        + (
            "residual synchronous control force accounted for"
            if d["force_corrected"]
            else "control currents not logged: the synchronous control force taken as zero"
        )
        + ")"
    )
    print(f"{'plane':>5} {'unbalance':>12} {'phase':>8}   {'correction':>12} {'at':>8}")
    for p in d["planes"]:
        print(
            f"{p['plane']:>5} {p['unbalance_gmm']:>9.1f} gmm {p['phase_deg']:>7.1f}d   "
            f"{p['correction_gmm']:>9.1f} gmm {p['correction_phase_deg']:>7.1f}d"
        )
    return 0


def add_analyze(sub) -> None:
    an = sub.add_parser(
        "analyze", help="linear analysis of a run's system: poles, margins, sensitivity, Nyquist, Campbell"
    )
    an.add_argument("run", help="run file whose system and parameters are analysed, or a system file (.ssd)")
    an.add_argument("--speeds", help="speeds in Hz, comma-separated (default: 0 and the machine's maximum)")
    an.add_argument("-o", "--output", default="analysis", help="folder for the PNG figures (default: analysis)")
    an.add_argument("--json", help="write every result to this JSON file")
    an.add_argument(
        "--at",
        choices=("nominal", "operating-point"),
        default="nominal",
        help="the actuator's nominal linear constants in every channel (default; Eq 3, what designs use), or a "
        "nonlinear actuator linearized per channel where the run rests (its levitated equilibrium)",
    )
    an.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    an.add_argument(
        "--swap",
        action="append",
        default=[],
        metavar="INSTANCE=FMU",
        help="analyse with an instance's FMU replaced, e.g. controller=MyController.fmu "
        "(an export-controller FMU of a continuous design)",
    )
    external(an)
    an.set_defaults(func=_analyze)


def add_sensitivity(sub) -> None:
    se = sub.add_parser(
        "sensitivity",
        help="the sensitivity function measured on the co-simulated machine (multisine at the controller "
        "output or the sensor, ISO 14839-3), beside the linear loop's",
    )
    se.add_argument("run", help="run file: its system, parameters and start (its events and inputs are left out)")
    se.add_argument("--speeds", help="speeds in Hz, comma-separated (default: 0 and the machine's maximum)")
    se.add_argument(
        "--cut",
        choices=("input", "output"),
        default="input",
        help="where the multisine goes: the controller output (input, the plant input, ISO 14839-3) or the "
        "measured displacement (output)",
    )
    se.add_argument(
        "--amplitude",
        type=float,
        help="amplitude of each line [A at the input cut, m at the output] (default: 0.01 A, 0.2 um)",
    )
    se.add_argument(
        "-o", "--output", default="sensitivity", help="folder for the table and figure (default: sensitivity)"
    )
    se.add_argument("--json", help="write the peaks to this JSON file")
    se.add_argument(
        "--at",
        choices=("nominal", "operating-point"),
        default="operating-point",
        help="the linear loop beside the measurement: linearized where the run rests (default, the machine "
        "measured), or with the actuator's nominal constants (analyze's default)",
    )
    se.set_defaults(func=_sensitivity)


def add_rotor_fem(sub) -> None:
    rf = sub.add_parser(
        "rotor-fem",
        help="a shaft drawing (TOML) to a machine's modal rotor data (Timoshenko FEM, "
        "free-free modes, modal reduction), with its frequencies, mode shapes and Campbell diagram",
    )
    rf.add_argument("shaft", help="shaft file (TOML: [material], [[section]], [[disk]], [[station]])")
    rf.add_argument("-o", "--output", required=True, help="machine folder to write rotor.toml (and pictures) into")
    rf.add_argument("--modes", type=int, default=2, help="bending modes kept (default 2; the two rigid modes always)")
    rf.add_argument(
        "--residual",
        action="store_true",
        help="add two residual modes of the bearing forces (modal "
        "truncation augmentation: the truncated modes' static flexibility, for accurate FRFs below the band)",
    )
    rf.add_argument("--like", help="machine folder whose other data, systems and run files a new machine copies")
    rf.add_argument(
        "--speed", type=float, help="speed [Hz] of the forward/backward split (default: --like's max_speed)"
    )
    rf.add_argument("--json", help="write the figures as JSON")
    rf.add_argument(
        "--max-elements",
        type=int,
        default=SHAFT_ELEMENTS,
        metavar="N",
        help=f"refuse a shaft of more elements than N, all sections together (default {SHAFT_ELEMENTS})",
    )
    rf.set_defaults(func=_rotor_fem)


def add_describe(sub) -> None:
    de = sub.add_parser("describe", help="describing functions of the saturating actuator (Fig 9, Fig 10)")
    de.add_argument("--vmax", default="150,75", help="amplifier voltage limits [V], comma-separated (default 150,75)")
    de.add_argument("-o", "--output", default="describe", help="folder for the figures (default: describe)")
    de.add_argument(
        "--sensor-error",
        type=float,
        default=0.0,
        help="relative sensor-sensitivity error of the large-signal ranges (Lantto's Fig 32: 0.1; default 0, the "
        "machine as simulated)",
    )
    de.add_argument("--csv", help="write the g_rel table to this CSV file")
    de.add_argument("--json", help="write force bandwidth, load capacity and the g_rel table to this JSON file")
    de.add_argument(
        "--system",
        default=str(SHIPPED / "system.ssd"),
        help="system (.ssd) or run file whose actuator and loop are described (default: the shipped Lantto system)",
    )
    external(de)
    de.set_defaults(func=_describe)


def add_sync(sub) -> None:
    sy = sub.add_parser("sync", help="synchronous amplitudes of displacements and control currents vs speed (Fig 44)")
    sy.add_argument("mcap", nargs="+", help="run-up recordings (rotor y_*, beta and controller i_ref_* logged)")
    sy.add_argument("-o", "--output", default="sync.png", help="PNG file (default sync.png)")
    sy.add_argument("--csv", help="CSV file of the amplitudes")
    sy.set_defaults(func=_sync)


def add_balance(sub) -> None:
    ba = sub.add_parser(
        "balance",
        help="balancing-plane unbalances from a compensated run-up, or runs at several constant speeds (Eq 47-50)",
    )
    ba.add_argument("mcap", nargs="+", help="the recording(s): one run-up, or runs at several speeds")
    ba.add_argument("--machine", help="machine folder (default: the machine of the recorded system)")
    ba.add_argument(
        "--from", dest="from_hz", type=float, help="lowest speed used [Hz] (default: the machine's [balance])"
    )
    ba.add_argument("--to", dest="to_hz", type=float, help="highest speed used [Hz] (default: the machine's [balance])")
    ba.add_argument("--noise", type=float, default=0.0, help="sensor noise added before estimation, RMS [m]")
    ba.add_argument(
        "--modes", type=int, help="modes in the model matrix T (default: the machine's [balance], else all)"
    )
    ba.add_argument("--skip", type=float, default=0.0, help="leave out the first seconds of each recording [s]")
    ba.set_defaults(func=_balance)
