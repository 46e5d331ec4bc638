"""The ``amb-cosim`` console script. It installs its SIGINT and SIGTERM handlers before anything
heavy is imported: a signal that arrives while the command starts (importing numpy, fmpy,
pydantic, ...) is kept in :data:`EARLY` and acted on once the command is known (a run stops
before its first step with its recording finished; any other command ends at once with 130 or
143), never a traceback. Importing this module is only for the console script: it takes over
the process's signals.
"""

from __future__ import annotations

import signal

#: the signals that arrived while the command was starting, by name
EARLY: list[str] = []


def _early(signum, frame) -> None:
    EARLY.append(signal.Signals(signum).name)


for _s in (signal.SIGINT, signal.SIGTERM):
    signal.signal(_s, _early)


def entry() -> None:
    from .main import entry as run_command  # the heavy imports, signals kept meanwhile

    run_command(EARLY)
