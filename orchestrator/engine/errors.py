"""The engine's errors, all in one place.

Those a user sees (one clear line, no traceback, a non-zero exit from the CLI): :class:`UserError`,
:class:`FmuFailure`, :class:`OutputFailure`; the ends of a run the master maps to its status:
:class:`Terminated` (an FMU ended it: status terminated), :class:`Diverged` (diverged),
:class:`Stopped` (a signal: interrupted).
"""


class UserError(Exception):
    """Bad input (files, names, values) the user can fix; the message says what and where."""


class FmuFailure(Exception):
    """An FMU failed (a call returned Error or Fatal, or raised): the run stopped, its recording
    was finished; the message names the instance, the call and the time."""


class OutputFailure(Exception):
    """The recording could not be written (disk full, file too large, I/O error): the run stopped
    at the next step boundary; the file holds the chunks written before (``amb-cosim recover``)."""


#: exit codes of the CLI, documented in docs/explanation/runs.md and ``amb-cosim --help``
EXIT_OK, EXIT_DIVERGED, EXIT_BAD_INPUT, EXIT_FMU_FAILURE, EXIT_OUTPUT_FAILURE = 0, 1, 2, 3, 4
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


class Terminated(Exception):
    """An FMU asked to end the simulation (FMI 2.0: doStep returned Discard with the Terminated
    status; FMI 3.0: terminateSimulation or earlyReturn): a normal end of the run."""

    def __init__(self, instance: str, time: float, detail: str = ""):
        super().__init__(f"terminated by {instance} at t = {time:.9g} s{detail}")
        self.instance, self.time = instance, time


def mark_step(e: BaseException, k: int) -> None:
    """Note on ``e`` the communication point ``k`` it stopped the run at (kept where already noted)."""
    if not hasattr(e, "step"):
        e.step = k  # type: ignore[attr-defined]


def step_of(e: BaseException, default: int) -> int:
    """The communication point ``e`` stopped the run at (:func:`mark_step`), else ``default``."""
    return int(getattr(e, "step", default))


class Diverged(Exception):
    """A non-finite output, an exceeded limit or a non-converging loop: the run stops as diverged."""


class Stopped(Exception):
    """A stop requested by a signal, raised at a communication point: the run is interrupted."""
