"""Real-time pacing of the communication points (``--realtime FACTOR``)."""

from __future__ import annotations

import time as _time
from collections.abc import Callable


class Pacer:
    """Real-time pacing: point k of a run waits until wall-clock ``start + (t_k - t0) / factor``.
    A point reached later than that by more than one macro step (and at least :data:`JITTER`, the
    operating system's scheduling jitter) is an overrun; the first is reported (``warn``), all are
    counted with the worst lateness [s]."""

    #: lateness below this is the scheduler's, not the loop's [s]
    JITTER = 5e-3

    def __init__(self, factor: float, t0: float, h: float, warn: Callable[[float, str], None]):
        self.factor, self.t0, self.warn = factor, t0, warn
        self.tolerance = max(h / factor, self.JITTER)
        self.start = _time.perf_counter()
        self.overruns, self.worst = 0, 0.0

    def wait(self, t: float) -> None:
        target = self.start + (t - self.t0) / self.factor
        late = _time.perf_counter() - target
        if late < 0.0:
            _time.sleep(-late)
        elif late > self.tolerance:
            if not self.overruns:
                self.warn(
                    t,
                    f"real time x{self.factor:g}: the run cannot keep up (t = {t:.6g} s reached "
                    f"{late * 1e3:.3g} ms late); it goes on as fast as it can, overruns are counted",
                )
            self.overruns += 1
            self.worst = max(self.worst, late)
