"""Running and inspecting: ``run`` (a run file to MCAP), ``export-ssp``, ``info``, ``recover`` and ``plot`` of a recording."""

from __future__ import annotations

import json
import math
import sys

from ..engine.errors import EXIT_DIVERGED, EXIT_OK, EXIT_SIGINT, EXIT_SIGTERM, UserError
from .common import EXIT_CODES, external, swaps


def _run(a) -> int:
    from ..amb.runtime.amb_stats import format_figures
    from ..amb.runtime.extensions import amb_extensions
    from ..engine.observe.summary import Progress, format_summary
    from ..engine.run import run_file

    swap = swaps(a.swap)
    obs = [Progress()] if sys.stderr.isatty() and not a.quiet and not a.fmu_log else []
    if a.realtime is not None and not a.realtime > 0:
        raise UserError(f"--realtime takes a positive factor (1 = real time), got {a.realtime}")
    if a.live_wait is not None and not a.live_wait > 0:
        raise UserError(f"--live-wait takes a positive number of seconds, got {a.live_wait}")
    live = None
    if a.live is not None or a.live_wait is not None:
        from ..engine.observe.live import LiveView

        live = LiveView(a.live or None, wait=a.live_wait, stop=a.stop)
        obs.append(live)
    try:
        summary, out = run_file(
            a.run,
            a.output,
            observers=obs,
            swap=swap,
            strict=a.strict,
            start=a.start,
            extensions=amb_extensions(a.fmi, quiet=False, native=a.native),
            stop=a.stop,
            fast_path=not a.python_loop,
            realtime=a.realtime,
            fmu_log=a.fmu_log,
            external_fmus=a.allow_external_fmus,
        )
    finally:
        if live is not None:
            live.close()
    print("\n".join([format_summary(summary), *format_figures(summary)]))
    print(f"recording        {out}")
    if summary["status"] not in ("ok", "terminated"):  # an FMU asking to end the run is a normal end
        print(f"amb-cosim: {summary['status']}: {summary['message']} (recording finished: {out})", file=sys.stderr)
    if summary["signal"]:
        return EXIT_SIGTERM if summary["signal"] == "SIGTERM" else EXIT_SIGINT
    return EXIT_OK if summary["status"] in ("ok", "terminated") else EXIT_DIVERGED


def _export_ssp(a) -> int:
    from ..amb.runtime.extensions import amb_extensions
    from ..engine.export_ssp import export_ssp

    swap = swaps(a.swap)
    d = export_ssp(
        a.run,
        a.output,
        swap=swap,
        strict=a.strict,
        extensions=amb_extensions(a.fmi, quiet=False, native=a.native),
        external_fmus=a.allow_external_fmus,
    )
    print(
        f"wrote {d['file']}: {len(d['components'])} components ({', '.join(d['components'])}), "
        f"{d['connections']} connections, {d['parameters']} parameter values (parameter set {d['parameter_set']!r}), "
        f"step {d['step']:g} s"
    )
    for x in d["left_out"]:
        print(f"not in SSP (apply it in the other tool): {x}")
    return 0


def _info(a) -> int:
    from ..amb.runtime.amb_stats import format_figures, recorded_figures
    from ..engine.observe.summary import format_summary
    from ..engine.readback.readback import info

    d = info(a.mcap)
    d.update(recorded_figures(a.mcap, d))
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
    print("\n".join([format_summary(d), *format_figures(d)]))
    if d["events"]:
        print("events")
        for e in d["events"]:
            print(f"  {e}")
    return 0


def _recover(a) -> int:
    from ..engine.readback.recover import recover

    d = recover(a.mcap, a.output)
    print(
        f"wrote {d['file']}: {d['messages']} messages on {d['channels']} channels up to t = {d['end']:.6g} s, "
        f"{d['attachments']} attachments"
    )
    print(f"the original stopped at: {d['stopped_at'] or 'its end (nothing was missing)'}")
    return 0


def _plot(a) -> int:
    from ..amb.analysis.plot import plot_run

    print(f"wrote {plot_run(a.mcap, a.output)}")
    return 0


def _layouts(a) -> int:
    from ..amb.analysis.viewer_layouts import write_layouts

    for f in write_layouts(a.output):
        print(f"wrote {f}")
    return 0


def add_layouts(sub) -> None:
    la = sub.add_parser(
        "layouts",
        help="write Foxglove and PlotJuggler layouts of the standard views (hammer test: Fig 31; run-up: Fig 44)",
    )
    la.add_argument("-o", "--output", default="layouts", help="folder to write them to (default: layouts)")
    la.set_defaults(func=_layouts)


def add_run(sub) -> None:
    r = sub.add_parser("run", help="run a run file (TOML) and record it to MCAP", epilog=EXIT_CODES)
    r.add_argument("run", help="run file, e.g. models/lantto/hammer.toml")
    r.add_argument("-o", "--output", help="MCAP file to write (default: from the run file)")
    r.add_argument("--swap", action="append", metavar="INSTANCE=FMU", help="replace one component's FMU for this run")
    r.add_argument(
        "--strict",
        action="store_true",
        help="refuse bindings and run parameters a swapped-in FMU does not have (default: drop them with a warning)",
    )
    r.add_argument("--start", help="override the run file's start: rest, settle (any FMUs) or levitated (ours)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.add_argument(
        "--native",
        action="store_true",
        help="our native (C) FMUs where they exist (the rotor, actuator, position controller, compensator and design controllers), pythonfmu ones elsewhere",
    )
    r.add_argument(
        "--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs (3: built with pythonfmu3)"
    )
    r.add_argument(
        "--python-loop",
        action="store_true",
        help="step every point in Python (default: blocks of points in the compiled loop where the system allows)",
    )
    r.add_argument(
        "--realtime",
        nargs="?",
        type=float,
        const=1.0,
        metavar="FACTOR",
        help="pace the run to wall-clock time x FACTOR (default 1 = real time); overruns are counted",
    )
    r.add_argument(
        "--fmu-log",
        action="store_true",
        help="switch the FMUs' debug logging on (all categories): every log line to stderr and /events "
        "(default: their warnings and errors, on /events)",
    )
    r.add_argument(
        "--live",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="serve the run over the Foxglove WebSocket protocol while it steps, at HOST:PORT, :PORT or PORT "
        "(default 127.0.0.1:8765, Foxglove's default connection); a client slower than the run loses the "
        "oldest messages, counted in the summary; the recording is written as usual",
    )
    r.add_argument(
        "--live-wait",
        nargs="?",
        type=float,
        const=math.inf,
        metavar="SECONDS",
        help="with --live: wait for a client to subscribe before the first step (at most SECONDS; default: until one does)",
    )
    external(r)
    r.set_defaults(func=_run)


def add_export_ssp(sub) -> None:
    ex = sub.add_parser("export-ssp", help="write a run's system as an SSP archive (.ssd + FMUs + SSV parameter sets)")
    ex.add_argument("run", help="run file, e.g. models/lantto/hammer.toml")
    ex.add_argument("-o", "--output", required=True, help=".ssp file to write")
    ex.add_argument("--swap", action="append", metavar="INSTANCE=FMU", help="replace one component's FMU")
    ex.add_argument("--strict", action="store_true", help="refuse bindings a swapped-in FMU does not have")
    ex.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    ex.add_argument("--native", action="store_true", help="pack the native (C) builds of our FMUs where they exist")
    external(ex)
    ex.set_defaults(func=_export_ssp)


def add_info(sub) -> None:
    i = sub.add_parser("info", help="channels, signals and summary of a recorded run")
    i.add_argument("mcap")
    i.add_argument("--json", action="store_true", help="machine-readable output")
    i.set_defaults(func=_info)


def add_recover(sub) -> None:
    rc = sub.add_parser("recover", help="salvage an unfinished MCAP (killed run, full disk) into a valid indexed file")
    rc.add_argument("mcap")
    rc.add_argument("-o", "--output", required=True, help="MCAP file to write")
    rc.set_defaults(func=_recover)


def add_plot(sub) -> None:
    pl = sub.add_parser(
        "plot",
        help="plot a recorded run (a rotor run: displacements, currents, voltages, orbit; else every logged output)",
    )
    pl.add_argument("mcap")
    pl.add_argument("-o", "--output", help="PNG file (default: next to the MCAP)")
    pl.set_defaults(func=_plot)
