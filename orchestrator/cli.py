"""``amb-cosim``: build FMUs, run a run file, inspect and plot its MCAP.

Every command is a thin front of a plain function; bad input gives one line on stderr and
exit code 2, never a traceback. This is where the generic engine (``engine/``) and the AMB layer
(``amb/``: our FMUs, the levitated start, the analyses) are put together.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..models import SHIPPED, MachineError, machine
from .engine.errors import (EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_FMU_FAILURE, EXIT_OK, EXIT_OUTPUT_FAILURE,
                            EXIT_SIGINT, EXIT_SIGTERM, FmuFailure, OutputFailure, UserError)

EXIT_CODES = (f"exit codes: {EXIT_OK} ok, {EXIT_DIVERGED} diverged or a limit reached, {EXIT_BAD_INPUT} bad input, "
              f"{EXIT_FMU_FAILURE} FMU failure, {EXIT_OUTPUT_FAILURE} the recording could not be written (disk full), "
              f"{EXIT_SIGINT} stopped by SIGINT (Ctrl-C), {EXIT_SIGTERM} stopped by SIGTERM")


def _build(a) -> int:
    from ..fmus.build import build, ensure
    m = machine(a.machine)
    try:
        out = build(m, a.dest, fmi=a.fmi, native=a.native) if a.dest else ensure(m, fmi=a.fmi, quiet=False,
                                                                                   native=a.native)
    except ValueError as e:
        raise UserError(f"build: {e}") from None
    for ident, path in out.items():
        print(f"{ident:<15} {path}")
    return 0


def _export_controller(a) -> int:
    from ..fmus.export_controller import export_design_file

    def names(s):
        return [x.strip() for x in s.split(",")] if s else None

    def units(s):
        return None if not s else s.strip() if "," not in s else names(s)
    try:
        steady = [float(x) for x in a.steady_input.split(",")] if a.steady_input else None
        # the options given win over a .toml design's [export] table
        out = export_design_file(a.design, a.output, fmi=a.fmi, name=a.name, native=a.native,
                                 inputs=names(a.inputs), outputs=names(a.outputs), Ts=a.Ts, method=a.method,
                                 input_unit=units(a.input_unit), output_unit=units(a.output_unit), steady_input=steady)
    except ValueError as e:
        raise UserError(str(e)) from None
    print(f"wrote {out}")
    return 0


def _design_servo(a) -> int:
    from .amb.servo_design import design_servo
    m = machine(a.machine)
    out = Path(a.output) if a.output else m.folder / "servo.toml"
    try:
        d = design_servo(m, out)
    except (KeyError, ValueError) as e:           # missing settings, or no feasible design
        raise UserError(f"design-servo: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}") from None
    print(f"wrote {d['file']}: certified gamma {d['gamma']:.4g}, slowest pole {d['slowest_pole']:.4g} 1/s over the polytope")
    return 0


def _design(a) -> int:
    from .benchmarks.design import design
    m = machine(a.machine, may_lack=("design",))
    try:
        d = design(m, a.output)
    except (KeyError, ValueError) as e:           # missing settings, or no design
        raise UserError(f"design: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}") from None
    figures = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in d.items()
                        if k not in ("file", "method"))
    print(f"wrote {d['file']} ({d['method']}): {figures}")
    return 0


def _benchmark(a) -> int:
    from .benchmarks import benchmark
    name = a.name
    module, folder = benchmark(name)
    m = machine(a.machine or folder)
    out = Path(a.output)

    def progress(row):
        print(f"  {row['label']}: {row['mcap']}", file=sys.stderr, flush=True)
    try:
        res = module.reproduce(m, out, fmi=a.fmi, progress=progress)
    except (KeyError, ValueError) as e:
        raise UserError(f"benchmark {name}: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}") from None
    print(module.format_report(res))
    print(f"picture          {', '.join(res['pictures'])}")
    print(f"results          {res['json']}")
    return 0


def _sweep(a) -> int:
    from .sweeps.execute import run_sweep
    from .sweeps.spec import read_sweep
    sw = read_sweep(a.sweep)
    out = Path(a.output or Path(a.sweep).stem)
    if a.batch < 1:
        raise UserError(f"--batch must be a positive number of points per task, got {a.batch}")
    res = run_sweep(sw, out, scheduler=a.scheduler, workers=a.workers, progress=not a.quiet and sys.stderr.isatty(),
                    batch=a.batch)
    st = res["status"]
    print(f"points           {res['points']} ({res['resumed']} from an earlier run, {res['run']} run now)")
    print(f"finished         {res['finished']}: " + ", ".join(f"{n} {s.replace('_', ' ')}" for s, n in st.items()))
    print(f"results          {res['parquet']}, {res['csv']}")
    for key in ("picture", "envelope"):
        if res[key]:
            print(f"picture          {res[key]}")
    if res["interrupted"]:
        print(f"amb-cosim: sweep interrupted: {res['finished']} of {res['points']} points finished; run the same "
              f"command again to resume", file=sys.stderr)
        return EXIT_SIGINT
    return EXIT_OK


def _swaps(items) -> dict[str, Path]:
    swap = {}
    for s in items or []:
        if "=" not in s:
            raise UserError(f"--swap takes INSTANCE=path/to/file.fmu, got {s!r}")
        k, v = s.split("=", 1)
        swap[k] = Path(v)
    return swap


def _run(a) -> int:
    from .amb.extensions import amb_extensions
    from .engine.run import run_file
    from .engine.summary import Progress, format_summary
    swap = _swaps(a.swap)
    obs = [Progress()] if sys.stderr.isatty() and not a.quiet and not a.fmu_log else []
    if a.realtime is not None and not a.realtime > 0:
        raise UserError(f"--realtime takes a positive factor (1 = real time), got {a.realtime}")
    summary, out = run_file(a.run, a.output, observers=obs, swap=swap, strict=a.strict, start=a.start,
                            extensions=amb_extensions(a.fmi, quiet=False, native=a.native), stop=a.stop,
                            fast_path=not a.python_loop, realtime=a.realtime, fmu_log=a.fmu_log)
    print(format_summary(summary))
    print(f"recording        {out}")
    if summary["status"] not in ("ok", "terminated"):     # an FMU asking to end the run is a normal end
        print(f"amb-cosim: {summary['status']}: {summary['message']} (recording finished: {out})", file=sys.stderr)
    if summary["signal"]:
        return EXIT_SIGTERM if summary["signal"] == "SIGTERM" else EXIT_SIGINT
    return EXIT_OK if summary["status"] in ("ok", "terminated") else EXIT_DIVERGED


def _export_ssp(a) -> int:
    from .amb.extensions import amb_extensions
    from .engine.export_ssp import export_ssp
    swap = _swaps(a.swap)
    d = export_ssp(a.run, a.output, swap=swap, strict=a.strict,
                   extensions=amb_extensions(a.fmi, quiet=False, native=a.native))
    print(f"wrote {d['file']}: {len(d['components'])} components ({', '.join(d['components'])}), "
          f"{d['connections']} connections, {d['parameters']} parameter values (parameter set {d['parameter_set']!r}), "
          f"step {d['step']:g} s")
    for x in d["left_out"]:
        print(f"not in SSP (apply it in the other tool): {x}")
    return 0


def _info(a) -> int:
    from .engine.readback import info
    from .engine.summary import format_summary
    d = info(a.mcap)
    if a.json:
        print(json.dumps(d, indent=2, default=str))
        return 0
    print(f"file             {d['file']}")
    print(f"duration         {d['duration']:.6g} s  ({d['start']:.6g} .. {d['end']:.6g} s)")
    print("channels")
    for topic, c in d["channels"].items():
        sig = ", ".join(k for k in c["signals"] if k != "t")
        print(f"  {topic:<14} {c['messages']:>8} msgs  {c['schema']:<22} {sig}")
    print(f"attachments      {', '.join(d['attachments'])}")
    run = d["metadata"].get("run", {})
    if run:
        print(f"tool             {run.get('tool', '')}   started {run.get('wall_clock_start', '')}")
    print(format_summary(d))
    if d["events"]:
        print("events")
        for e in d["events"]:
            print(f"  {e}")
    return 0


def _recover(a) -> int:
    from .engine.recover import recover
    d = recover(a.mcap, a.output)
    print(f"wrote {d['file']}: {d['messages']} messages on {d['channels']} channels up to t = {d['end']:.6g} s, "
          f"{d['attachments']} attachments")
    print(f"the original stopped at: {d['stopped_at'] or 'its end (nothing was missing)'}")
    return 0


def _plot(a) -> int:
    from .amb.plot import plot_run
    print(f"wrote {plot_run(a.mcap, a.output)}")
    return 0


def _analyze(a) -> int:
    from .amb import analysis_plots as ap
    from .amb.analyze import analyze, format_table, loop_from_run, public
    loop, gain, desc = loop_from_run(a.run, fmi=a.fmi, swap=_swaps(a.swap))
    if a.speeds:
        try:
            speeds = [float(x) for x in a.speeds.split(",")]
        except ValueError:
            raise UserError(f"--speeds takes comma-separated speeds in Hz, got {a.speeds!r}") from None
    else:
        speeds = sorted({0.0, desc["max_speed"]})
    res = analyze(loop, speeds, gain=gain, settings=desc["settings"])
    print(format_table(res, desc))
    out = Path(a.output)
    out.mkdir(parents=True, exist_ok=True)
    figs = [ap.nyquist(res, k, out / f"nyquist_{k}Hz.png") for k in res["speeds"]]
    if desc["settings"].bending_band is not None:
        figs += [ap.bending_nyquist(res, k, out / f"nyquist_bending_{k}Hz.png") for k in res["speeds"]]
    figs += [ap.campbell_plot(res, out / "campbell.png"), ap.sensitivity_plot(res, loop, out / "sensitivity.png"),
             ap.bode_plot(res, loop, out / "bode.png"), ap.per_end_plot(res, out / "per_end_gains.png")]
    print("figures          " + ", ".join(str(f) for f in figs))
    if a.json:
        d = {k: v for k, v in desc.items() if k != "settings"}
        Path(a.json).write_text(json.dumps({"description": d, **public(res)}, indent=1))
        print(f"results          {a.json}")
    return 0 if all(s["stable"] for s in res["speeds"].values()) else 1


def _rotor_fem(a) -> int:
    from .amb.rotor_fem import format_figures, rotor_fem
    fig = rotor_fem(a.shaft, a.output, bending=a.modes, like=a.like, speed_hz=a.speed, residual=a.residual)
    print(format_figures(fig))
    if a.json:
        Path(a.json).write_text(json.dumps(fig, indent=1))
        print(f"results          {a.json}")
    return 0


def _describe(a) -> int:
    import numpy as np
    from .amb.describe import describe, write
    try:
        vmax = [float(x) for x in a.vmax.split(",")]
    except ValueError:
        raise UserError(f"--vmax takes comma-separated voltages, got {a.vmax!r}") from None
    if any(v <= 0 for v in vmax):
        raise UserError("--vmax voltages must be positive")
    from .amb.analyze import loop_from_run
    loop, _, _ = loop_from_run(a.system)
    res = describe(loop.actuator, vmax, loop)
    print(f"force bandwidth (Eq 4)   {res['force_bandwidth_hz']:.1f} Hz")
    print(f"static load capacity     {res['static_load_capacity_n']:.0f} N (one magnet at i_max, nominal gap)")
    print(f"zero-load linearization  h_f = {res['linearization']['h_f']:.1f} N/A, c = {res['linearization']['c']:.3g} N/m")
    ind = res["inductance"]
    print(f"inductance models        Eq 4 with the falling L(i) {ind['bandwidth_falling_hz']:.1f} Hz, with a constant "
          f"L_dyn0 = {ind['L0_h'] * 1e3:g} mH {ind['bandwidth_constant_hz']:.1f} Hz (this system: "
          f"{'falling' if ind['variable_inductance'] else 'constant'}); a constant "
          f"{ind['constant_for_falling_bandwidth_h'] * 1e3:.1f} mH has the falling one's bandwidth")
    from .amb.describe import FIG9_AMPS
    k3 = FIG9_AMPS.index(3.0)
    for V, tab in res["fig9"].items():
        g = np.array(tab["300"])[k3]
        print(f"V_max {V:>5} V: g_rel at 300 Hz, 3 A: |g| {abs(g):.2f}, phase {np.degrees(np.angle(g)):.1f} deg")
    ls = res["large_signal"]
    print(f"large signal (Fig 32): small-signal gain limit {ls['small_signal_gain_limit']:.2f} x the Eq 3 loop")
    for V, d in ls["vmax"].items():
        verdict = "limit cycle possible first" if d["limit_cycle_before_small_signal_instability"] else "small-signal limit comes first"
        print(f"  V_max {V:>5} V: limit-cycle gain {d['limit_cycle_gain']:.2f} ({d['at_frequency_hz']} Hz, "
              f"{d['at_amplitude_a']:g} A) -> {verdict}")
    files = write(res, Path(a.output), a.csv, a.json)
    print("wrote            " + ", ".join(map(str, files)))
    return 0


def _sync(a) -> int:
    from .amb.unbalance import write_sync
    files = write_sync([Path(m) for m in a.mcap], Path(a.output), Path(a.csv) if a.csv else None)
    print("wrote            " + ", ".join(map(str, files)))
    return 0


def _balance(a) -> int:
    from .amb.unbalance import balance, recorded_machine
    mcaps = [Path(x) for x in a.mcap]
    m = machine(a.machine) if a.machine else recorded_machine(mcaps[0])
    d = balance(mcaps, m, a.from_hz, a.to_hz, a.noise, a.modes, skip=a.skip)
    print(f"balancing from {d['speeds']} windows of {d['recordings']} recording(s) ({d['from_hz']:g}-{d['to_hz']:g} Hz, "
          f"{d['modes']} modes, sensor noise {a.noise * 1e6:g} um, position stiffness {d['position_stiffness']:.3g} N/m; "
          + ("residual synchronous control force accounted for" if d["force_corrected"] else
             "control currents not logged: the synchronous control force taken as zero") + ")")
    print(f"{'plane':>5} {'unbalance':>12} {'phase':>8}   {'correction':>12} {'at':>8}")
    for p in d["planes"]:
        print(f"{p['plane']:>5} {p['unbalance_gmm']:>9.1f} gmm {p['phase_deg']:>7.1f}d   "
              f"{p['correction_gmm']:>9.1f} gmm {p['correction_phase_deg']:>7.1f}d")
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="amb-cosim", description="Co-simulation of active-magnetic-bearing rotor systems (FMI, SSP, MCAP)",
                                epilog=EXIT_CODES)
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="build the rotor, actuator, controller and compensator FMUs of a machine")
    b.add_argument("--machine", default=str(SHIPPED), help="machine folder (with machine.toml; default: the shipped Lantto machine)")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3)")
    b.add_argument("--dest", help="output folder (default: the per-user FMU cache, $AMB_COSIM_FMU_DIR to move it)")
    b.add_argument("--native", action="store_true",
                   help="the native (C, FMI 2.0) builds of the FMUs that have one (the rotor, actuator, position controller, compensator and design controllers)")
    b.set_defaults(func=_build)
    ec = sub.add_parser("export-controller", help="turn a controller design (.npz, .toml, .py) into an FMU")
    ec.add_argument("design", help=".npz (A, B, C, D[, dt]), .toml ([ss] or [tf] table) or .py (a design() function "
                                   "returning a python-control StateSpace or TransferFunction)")
    ec.add_argument("-o", "--output", required=True, help="FMU file to write (its stem is the model identifier)")
    ec.add_argument("--inputs", help="comma-separated input names (default u_1,u_2,..)")
    ec.add_argument("--outputs", help="comma-separated output names (default y_1,y_2,..)")
    ec.add_argument("--input-unit", help="unit of every input, or one per input, comma-separated (e.g. m)")
    ec.add_argument("--output-unit", help="unit of every output, or one per output (e.g. A)")
    ec.add_argument("--Ts", type=float, help="sample period [s] for a continuous design")
    ec.add_argument("--method", choices=("tustin", "zoh", "foh"), help="discretization (default: the design file's "
                                                                        "[export] method, else tustin)")
    ec.add_argument("--steady-input", help="comma-separated constant input the state starts in equilibrium for (default: at rest)")
    ec.add_argument("--name", help="model identifier (default: the output file's stem)")
    ec.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    ec.add_argument("--native", action="store_true",
                    help="a C FMU (FMI 2.0, compiled with the system C compiler): no Python needed in the host")
    ec.set_defaults(func=_export_controller)
    ds = sub.add_parser("design-servo", help="LMI H-infinity state feedback of a voltage-input machine (the MBC500) "
                                             "over its uncertainty polytope")
    ds.add_argument("--machine", required=True, help="machine folder with plant data, [uncertainty], [lmi] and [servo]")
    ds.add_argument("-o", "--output", help="servo data file to write (default: the machine's servo.toml)")
    ds.set_defaults(func=_design_servo)
    dg = sub.add_parser("design", help="a benchmark machine's controller design from its data (two-loop H-infinity "
                                       "by mixsyn, or pole placement by Ackermann's formula), written as its design file")
    dg.add_argument("--machine", required=True, help="machine folder with a [design] table in machine.toml")
    dg.add_argument("-o", "--output", help="design file to write (default: the machine's design file)")
    dg.set_defaults(func=_design)
    from .benchmarks import BENCHMARKS
    bm = sub.add_parser("benchmark", help="reproduce a robust-control benchmark (Wie-Bernstein, Ackermann's examples, "
                                          "Lantto's H-infinity designs): designs, co-simulation, MCAPs, pictures, tables")
    bm.add_argument("name", choices=sorted(BENCHMARKS), help="the benchmark")
    bm.add_argument("-o", "--output", default="benchmark", help="folder for MCAPs, pictures and results (default: benchmark)")
    bm.add_argument("--machine", help="machine folder (default: the shipped one of the benchmark)")
    bm.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    bm.set_defaults(func=_benchmark)
    r = sub.add_parser("run", help="run a run file (TOML) and record it to MCAP", epilog=EXIT_CODES)
    r.add_argument("run", help="run file, e.g. models/lantto/hammer.toml")
    r.add_argument("-o", "--output", help="MCAP file to write (default: from the run file)")
    r.add_argument("--swap", action="append", metavar="INSTANCE=FMU", help="replace one component's FMU for this run")
    r.add_argument("--strict", action="store_true",
                   help="refuse bindings and run parameters a swapped-in FMU does not have (default: drop them with a warning)")
    r.add_argument("--start", help="override the run file's start: rest, settle (any FMUs) or levitated (ours)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.add_argument("--native", action="store_true",
                   help="our native (C) FMUs where they exist (the rotor, actuator, position controller, compensator and design controllers), pythonfmu ones elsewhere")
    r.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version of our own FMUs (3: built with pythonfmu3)")
    r.add_argument("--python-loop", action="store_true",
                   help="step every point in Python (default: blocks of points in the compiled loop where the system allows)")
    r.add_argument("--realtime", nargs="?", type=float, const=1.0, metavar="FACTOR",
                   help="pace the run to wall-clock time x FACTOR (default 1 = real time); overruns are counted")
    r.add_argument("--fmu-log", action="store_true",
                   help="switch the FMUs' debug logging on (all categories): every log line to stderr and /events "
                        "(default: their warnings and errors, on /events)")
    r.set_defaults(func=_run)
    sw = sub.add_parser("sweep", help="run a base run over a parameter set on Dask (local processes by default)",
                        epilog=EXIT_CODES)
    sw.add_argument("sweep", help="sweep file (TOML), e.g. models/lantto/sweeps/gain.toml")
    sw.add_argument("-o", "--output", help="results folder (default: the sweep file's name); a re-run resumes")
    sw.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sw.add_argument("--batch", type=int, default=1, help="points per Dask task (default 1; more for many short points)")
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_sweep)
    ex = sub.add_parser("export-ssp", help="write a run's system as an SSP archive (.ssd + FMUs + SSV parameter sets)")
    ex.add_argument("run", help="run file, e.g. models/lantto/hammer.toml")
    ex.add_argument("-o", "--output", required=True, help=".ssp file to write")
    ex.add_argument("--swap", action="append", metavar="INSTANCE=FMU", help="replace one component's FMU")
    ex.add_argument("--strict", action="store_true", help="refuse bindings a swapped-in FMU does not have")
    ex.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    ex.add_argument("--native", action="store_true", help="pack the native (C) builds of our FMUs where they exist")
    ex.set_defaults(func=_export_ssp)
    i = sub.add_parser("info", help="channels, signals and summary of a recorded run")
    i.add_argument("mcap")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.set_defaults(func=_info)
    rc = sub.add_parser("recover", help="salvage an unfinished MCAP (killed run, full disk) into a valid indexed file")
    rc.add_argument("mcap")
    rc.add_argument("-o", "--output", required=True, help="MCAP file to write")
    rc.set_defaults(func=_recover)
    pl = sub.add_parser("plot", help="plot a recorded run (displacements, currents, voltages, orbit)")
    pl.add_argument("mcap")
    pl.add_argument("-o", "--output", help="PNG file (default: next to the MCAP)")
    pl.set_defaults(func=_plot)
    an = sub.add_parser("analyze", help="linear analysis of a run's system: poles, margins, sensitivity, Nyquist, Campbell")
    an.add_argument("run", help="run file whose system and parameters are analysed, or a system file (.ssd)")
    an.add_argument("--speeds", help="speeds in Hz, comma-separated (default: 0 and the machine's maximum)")
    an.add_argument("-o", "--output", default="analysis", help="folder for the PNG figures (default: analysis)")
    an.add_argument("--json", help="write every result to this JSON file")
    an.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    an.add_argument("--swap", action="append", default=[], metavar="INSTANCE=FMU",
                    help="analyse with an instance's FMU replaced, e.g. controller=MyController.fmu "
                         "(an export-controller FMU of a continuous design)")
    an.set_defaults(func=_analyze)
    rf = sub.add_parser("rotor-fem", help="a shaft drawing (TOML) to a machine's modal rotor data (Timoshenko FEM, "
                        "free-free modes, modal reduction), with its frequencies, mode shapes and Campbell diagram")
    rf.add_argument("shaft", help="shaft file (TOML: [material], [[section]], [[disk]], [[station]])")
    rf.add_argument("-o", "--output", required=True, help="machine folder to write rotor.toml (and pictures) into")
    rf.add_argument("--modes", type=int, default=2, help="bending modes kept (default 2; the two rigid modes always)")
    rf.add_argument("--residual", action="store_true", help="add two residual modes of the bearing forces (modal "
                    "truncation augmentation: the truncated modes' static flexibility, for accurate FRFs below the band)")
    rf.add_argument("--like", help="machine folder whose other data, systems and run files a new machine copies")
    rf.add_argument("--speed", type=float, help="speed [Hz] of the forward/backward split (default: --like's max_speed)")
    rf.add_argument("--json", help="write the figures as JSON")
    rf.set_defaults(func=_rotor_fem)
    de = sub.add_parser("describe", help="describing functions of the saturating actuator (Fig 9, Fig 10)")
    de.add_argument("--vmax", default="150,75", help="amplifier voltage limits [V], comma-separated (default 150,75)")
    de.add_argument("-o", "--output", default="describe", help="folder for the figures (default: describe)")
    de.add_argument("--csv", help="write the g_rel table to this CSV file")
    de.add_argument("--json", help="write force bandwidth, load capacity and the g_rel table to this JSON file")
    de.add_argument("--system", default=str(SHIPPED / "system.ssd"),
                    help="system (.ssd) or run file whose actuator and loop are described (default: the shipped Lantto system)")
    de.set_defaults(func=_describe)
    sy = sub.add_parser("sync", help="synchronous amplitudes of displacements and control currents vs speed (Fig 44)")
    sy.add_argument("mcap", nargs="+", help="run-up recordings (rotor y_*, beta and controller i_ref_* logged)")
    sy.add_argument("-o", "--output", default="sync.png", help="PNG file (default sync.png)")
    sy.add_argument("--csv", help="CSV file of the amplitudes")
    sy.set_defaults(func=_sync)
    ba = sub.add_parser("balance", help="balancing-plane unbalances from a compensated run-up, or runs at several "
                        "constant speeds (Eq 47-50)")
    ba.add_argument("mcap", nargs="+", help="the recording(s): one run-up, or runs at several speeds")
    ba.add_argument("--machine", help="machine folder (default: the machine of the recorded system)")
    ba.add_argument("--from", dest="from_hz", type=float, help="lowest speed used [Hz] (default: the machine's [balance])")
    ba.add_argument("--to", dest="to_hz", type=float, help="highest speed used [Hz] (default: the machine's [balance])")
    ba.add_argument("--noise", type=float, default=0.0, help="sensor noise added before estimation, RMS [m]")
    ba.add_argument("--modes", type=int, help="modes in the model matrix T (default: the machine's [balance], else all)")
    ba.add_argument("--skip", type=float, default=0.0, help="leave out the first seconds of each recording [s]")
    ba.set_defaults(func=_balance)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        if args.cmd == "run":       # signals from here on stop the run at a step boundary
            from .engine.signals import deferred_signals
            args.stop = []
            with deferred_signals(args.stop):
                return args.func(args)
        return args.func(args)
    except (UserError, MachineError) as e:
        print(f"amb-cosim: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FmuFailure as e:
        print(f"amb-cosim: FMU failure: {e}", file=sys.stderr)
        return EXIT_FMU_FAILURE
    except OutputFailure as e:
        print(f"amb-cosim: output failure: {e}", file=sys.stderr)
        return EXIT_OUTPUT_FAILURE
    except KeyboardInterrupt:
        print("amb-cosim: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    except BrokenPipeError:          # output piped into e.g. `head`: stop quietly
        sys.stderr.close()
        return 0


def entry() -> None:
    """The ``amb-cosim`` command: :func:`main`, then an exit without interpreter finalization.

    pythonfmu's native loader frees memory at interpreter finalization that is no longer its own
    (``free(): corrupted unsorted chunks`` after a finished run, about 1 process in 12, seen in CI
    after fig33/fig35 runs). By the time :func:`main` returns everything of ours is closed:
    recordings finished, FMU instances freed, extracted folders removed. So the atexit handlers
    run, the streams are flushed, and the process ends with ``os._exit``, skipping the
    finalization (and the native libraries' static destructors) where the crash happens.
    """
    import atexit
    import os
    try:
        code = main()
    except SystemExit as e:             # argparse: --help, usage errors
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    except BaseException:
        import traceback
        traceback.print_exc()
        code = 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    entry()
