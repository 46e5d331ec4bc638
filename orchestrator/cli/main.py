"""``amb-cosim``: the command line. One module per command family registers its subcommands
(:data:`COMMANDS`, in the order ``--help`` lists them); :func:`main` maps the errors to exit codes.

Every command is a thin front of a plain function; bad input gives one line on stderr and
exit code 2, never a traceback. This is where the generic engine (``engine/``) and the AMB layer
(``amb/``: our FMUs, the levitated start, the analyses) are put together.
"""

from __future__ import annotations

import argparse
import difflib
import errno
import signal
import sys
from collections.abc import Callable
from importlib.metadata import version
from typing import NoReturn

from ...models import MachineError
from ..engine.errors import (
    EXIT_BAD_INPUT,
    EXIT_FMU_FAILURE,
    EXIT_OUTPUT_FAILURE,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    FmuFailure,
    OutputFailure,
    UserError,
)
from . import analyze, build, run, studies, sweep, tune
from .common import EXIT_CODES

#: every subcommand's registration, in the order of ``amb-cosim --help``
COMMANDS = (
    build.add_build,
    build.add_export_controller,
    studies.add_design_servo,
    studies.add_design,
    studies.add_benchmark,
    studies.add_validate,
    run.add_run,
    sweep.add_sweep,
    tune.add_tune,
    run.add_export_ssp,
    run.add_info,
    run.add_recover,
    run.add_plot,
    run.add_layouts,
    analyze.add_analyze,
    analyze.add_sensitivity,
    analyze.add_rotor_fem,
    analyze.add_describe,
    analyze.add_sync,
    analyze.add_balance,
)


def parser() -> argparse.ArgumentParser:
    import shtab

    p = argparse.ArgumentParser(
        prog="amb-cosim",
        description="Co-simulation of active-magnetic-bearing rotor systems (FMI, SSP, MCAP)",
        epilog=EXIT_CODES,
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {version('amb-cosim')}")
    shtab.add_argument_to(p, "--print-completion", help="print a shell completion script for the shell named")
    p._option_string_actions["--print-completion"].metavar = "SHELL"
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return p


def subcommands(p: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """{name: parser} of ``p``'s subcommands, in the order ``--help`` lists them."""
    (action,) = (a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def unknown_command(p: argparse.ArgumentParser, argv: list[str]) -> str | None:
    """The one-line error for a first word that is no subcommand, with the closest ones, or None."""
    first = next((a for a in argv if not a.startswith("-")), None)
    names = subcommands(p)
    if first is None or first in names or argv.index(first) != 0:
        return None
    close = difflib.get_close_matches(first, list(names), n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(close)}?" if close else f"; the commands are {', '.join(names)}"
    return f"unknown command '{first}'{hint}"


def main(argv: list[str] | None = None, early: list[str] | None = None) -> int:
    """Run the command of ``argv`` (default: the process's arguments); its exit code. ``early``:
    the signals the console script kept while the command started (:mod:`.command`)."""
    early = [] if early is None else early
    p = parser()
    argv = sys.argv[1:] if argv is None else argv
    if (unknown := unknown_command(p, argv)) is not None:
        print(f"amb-cosim: error: {unknown} (amb-cosim --help lists them)", file=sys.stderr)
        return EXIT_BAD_INPUT
    args = p.parse_args(argv)
    try:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # Python's own handlers again
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if args.cmd == "run":  # signals from here on (and any kept at start) stop the run at a step boundary
            from ..engine.step.signals import deferred_signals

            args.stop = early
            with deferred_signals(args.stop):
                return args.func(args)
        if early:  # a signal while the command started: it does not run
            print(f"amb-cosim: stopped by {early[0]} before {args.cmd} started", file=sys.stderr)
            return EXIT_SIGTERM if early[0] == "SIGTERM" else EXIT_SIGINT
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
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        sys.stderr.close()
        return 0
    except OSError as e:  # a path given cannot be used (a figure or table to /proc, a full disk)
        where = f"{e.filename}: " if e.filename else ""
        if e.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
            print(f"amb-cosim: output failure: {where}{e.strerror}", file=sys.stderr)
            return EXIT_OUTPUT_FAILURE
        print(f"amb-cosim: error: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("amb-cosim: interrupted", file=sys.stderr)
        return EXIT_SIGINT


def entry(early: list[str] | None = None) -> None:
    """The ``amb-cosim`` command (through :mod:`.command`): :func:`main`, then an exit without
    interpreter finalization (:func:`exit_after`)."""
    exit_after(lambda: main(early=early))


def exit_after(run: Callable[[], int | None]) -> NoReturn:
    """Run ``run`` and end the process with its exit status (None: 0) without interpreter
    finalization: the command's way to end, and that of any program of ours that loads pythonfmu
    FMUs in its own process (the benchmarks).

    pythonfmu's native loader frees memory at interpreter finalization that is no longer its own
    (``free(): corrupted unsorted chunks`` or ``corrupted double-linked list`` after a finished
    run, about 1 process in 12, seen in CI after fig33/fig35 runs and after a benchmark). By the
    time ``run`` returns everything of ours is closed: recordings finished, FMU instances freed,
    extracted folders removed. So the atexit handlers run, the streams are flushed, and the
    process ends with ``os._exit``, skipping the finalization (and the native libraries' static
    destructors) where the crash happens.
    """
    import atexit
    import os

    try:
        code = run() or 0
    except SystemExit as e:  # argparse: --help, usage errors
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
