"""Events from flag outputs: saturation onset (``sat_*``), retainer contact (``contact_*``) and
the rotor on the stator poles (``stator_contact_*``).

Watches the logged flags and reports each onset (0 -> 1) on the event channel; an onset counts
again only after the flag stayed 0 for ``quiet`` seconds, and at most ``limit`` onsets per flag
are reported.
"""

from __future__ import annotations

import numpy as np

from ...engine.observe.observer import Observer, RunInfo

MESSAGES = {
    "sat": "voltage/current limit reached on {inst} axis {ch}",
    "contact": "retainer bearing contact at {inst} end {ch} (|p| >= clearance)",
    "stator": "the rotor is on the stator poles at {inst} end {ch} (radial displacement >= air gap)",
}


class FlagEvents(Observer):
    """Reports flag onsets; ``quiet`` [s] of the flag at 0 before an onset counts again, at most
    ``limit`` onsets per flag."""

    def __init__(self, quiet: float = 2e-3, limit: int = 100):
        self.quiet = quiet
        self.limit = limit

    def start(self, run: RunInfo) -> None:
        self.emit = run.emit
        self.watch = []  # [buffer, index, kind, instance, channel, last time on [s], onsets, on at the last point]
        for ch in run.channels:
            for j, n in enumerate(ch.names):
                kind = n.split("_", 1)[0]
                if kind in MESSAGES and "_" in n:
                    self.watch.append(
                        [ch.buffer, ch.index[j], kind, ch.instance, n.rsplit("_", 1)[1], -1e300, 0, False]
                    )
        self._columns: np.ndarray | None = None  # the flags' columns in the compiled loop's rows

    def sample(self, t: float, k: int) -> None:
        for w in self.watch:
            self._point(w, t, w[0][w[1]] >= 0.5)

    def _point(self, w: list, t: float, on: bool) -> None:
        """One point of flag ``w``: report an onset that counts; remember the state."""
        _, _, kind, inst, chn, last_on, count, was = w
        if on and not was and t - last_on > self.quiet and count < self.limit:
            level = "WARNING" if kind in ("contact", "stator") else "INFO"
            self.emit(t, level, MESSAGES[kind].format(inst=inst, ch=chn))
            w[6] = count + 1
        if on:
            w[5] = t
        w[7] = on

    def sample_rows(self, ts, ks, rows, column) -> None:
        """A block of points: only the points where a flag changes go through :meth:`_point`
        (the same events as point by point)."""
        if not self.watch:
            return
        if self._columns is None:
            self._columns = np.array([column(w[0]) + w[1] for w in self.watch])
        on = rows[:, self._columns] >= 0.5  # points x flags
        changed = np.empty_like(on)
        changed[0] = on[0] != np.array([w[7] for w in self.watch])
        np.not_equal(on[1:], on[:-1], out=changed[1:])
        for j in np.flatnonzero(changed.any(axis=0)):
            w = self.watch[j]
            for r in np.flatnonzero(changed[:, j]):
                if not on[r, j] and r:  # falls to 0: it was on until the point before
                    w[5] = float(ts[r - 1])
                self._point(w, float(ts[r]), bool(on[r, j]))
        for j in np.flatnonzero(on[-1]):
            self.watch[j][5] = float(ts[-1])
