"""User-facing errors: one clear line, no traceback, non-zero exit from the CLI."""


class UserError(Exception):
    """Bad input (files, names, values) the user can fix; the message says what and where."""


class FmuFailure(Exception):
    """An FMU failed (a call returned Error or Fatal, or raised): the run stopped, its recording
    was finished; the message names the instance, the call and the time."""


class OutputFailure(Exception):
    """The recording could not be written (disk full, file too large, I/O error): the run stopped
    at the next step boundary; the file holds the chunks written before (``amb-cosim recover``)."""


#: exit codes of the CLI, documented in the README and ``amb-cosim --help``
EXIT_OK, EXIT_DIVERGED, EXIT_BAD_INPUT, EXIT_FMU_FAILURE, EXIT_OUTPUT_FAILURE = 0, 1, 2, 3, 4
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


class Terminated(Exception):
    """An FMU asked to end the simulation (FMI 2.0: doStep returned Discard with the Terminated
    status; FMI 3.0: terminateSimulation or earlyReturn): a normal end of the run."""

    def __init__(self, instance: str, time: float, detail: str = ""):
        super().__init__(f"terminated by {instance} at t = {time:.9g} s{detail}")
        self.instance, self.time = instance, time
