"""What several command families share: the exit codes' epilog, ``--swap`` parsing and
``--allow-external-fmus``."""

from __future__ import annotations

from pathlib import Path

from ..engine.errors import (
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_FMU_FAILURE,
    EXIT_OK,
    EXIT_OUTPUT_FAILURE,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    UserError,
)

#: the epilog of the commands that run something
EXIT_CODES = (
    f"exit codes: {EXIT_OK} ok, {EXIT_DIVERGED} diverged or a limit reached, {EXIT_BAD_INPUT} bad input, "
    f"{EXIT_FMU_FAILURE} FMU failure, {EXIT_OUTPUT_FAILURE} the recording could not be written (disk full), "
    f"{EXIT_SIGINT} stopped by SIGINT (Ctrl-C), {EXIT_SIGTERM} stopped by SIGTERM"
)


def external(parser) -> None:
    """Add ``--allow-external-fmus`` to a command that loads a system."""
    parser.add_argument(
        "--allow-external-fmus",
        action="store_true",
        help="load FMUs that the .ssd names outside its own folder (absolute paths, ../, links leading out); "
        "default: refused, so that a system from elsewhere runs only the FMUs it brings",
    )


def swaps(items) -> dict[str, Path]:
    """``--swap INSTANCE=FMU`` arguments as {instance: path}."""
    swap = {}
    for s in items or []:
        if "=" not in s:
            raise UserError(f"--swap takes INSTANCE=path/to/file.fmu, got {s!r}")
        k, v = s.split("=", 1)
        swap[k] = Path(v)
    return swap
