"""Signals during a run: SIGINT and SIGTERM become a stop request the master honours at the next
communication point. A light module (no numpy, no fmpy): the CLI installs the handlers before
the heavy imports, so a signal that arrives while the FMUs load is deferred too."""

from __future__ import annotations

import signal
from contextlib import contextmanager


@contextmanager
def deferred_signals(stop: list[str]):
    """While active, SIGINT and SIGTERM only append their name to ``stop`` (the master stops at
    the next communication point); a signal is never delivered into an FMU's Python as an
    exception. A second signal of the same kind acts as usual (the user insists)."""

    def handler(signum, frame):
        name = signal.Signals(signum).name
        if name in stop:
            signal.signal(signum, previous[signum])
            signal.raise_signal(signum)
        stop.append(name)

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in previous:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
