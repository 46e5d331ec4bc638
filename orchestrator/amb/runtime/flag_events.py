"""Events from flag outputs: saturation onset (``sat_*``), retainer contact (``contact_*``) and
the rotor on the stator poles (``stator_contact_*``).

Watches the logged flags and reports each onset (0 -> 1) on the event channel; an onset counts
again only after the flag stayed 0 for ``quiet`` seconds, and at most ``limit`` onsets per flag
are reported.
"""

from __future__ import annotations

from ...engine.observe.observer import Observer, RunInfo

MESSAGES = {
    "sat": "voltage/current limit reached on {inst} axis {ch}",
    "contact": "retainer bearing contact at {inst} end {ch} (|p| >= clearance)",
    "stator": "the rotor is on the stator poles at {inst} end {ch} (radial displacement >= air gap)",
}


class FlagEvents(Observer):
    def __init__(self, quiet: float = 2e-3, limit: int = 100):
        self.quiet = quiet
        self.limit = limit

    def start(self, run: RunInfo) -> None:
        self.emit = run.emit
        self.watch = []
        for ch in run.channels:
            for j, n in enumerate(ch.names):
                kind = n.split("_", 1)[0]
                if kind in MESSAGES and "_" in n:
                    self.watch.append(
                        [ch.buffer, ch.index[j], kind, ch.instance, n.rsplit("_", 1)[1], -1e300, 0, False]
                    )

    def sample(self, t: float, k: int) -> None:
        for w in self.watch:
            buf, i, kind, inst, chn, last_on, count, was = w
            on = buf[i] >= 0.5
            if on and not was and t - last_on > self.quiet and count < self.limit:
                level = "WARNING" if kind in ("contact", "stator") else "INFO"
                self.emit(t, level, MESSAGES[kind].format(inst=inst, ch=chn))
                w[6] = count + 1
            if on:
                w[5] = t
            w[7] = on
