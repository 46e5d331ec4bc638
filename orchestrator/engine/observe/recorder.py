"""In-memory recording of a run (numpy arrays), for analysis scripts, tests and benchmarks."""

from __future__ import annotations

from typing import Any

import numpy as np

from .observer import Observer, RunInfo, RunResult


class MemoryRecorder(Observer):
    """Keeps every logged sample: ``rec[instance][variable]`` -> array, ``rec.t`` -> times [s]."""

    records = True

    def start(self, run: RunInfo) -> None:
        self._chans: list[tuple[str, list[str], Any, list[int], Any, list[int]]] = [
            (ch.instance, ch.names + ch.extra_names, ch.buffer, ch.index, ch.extra_buffer, ch.extra_index)
            for ch in run.channels
        ]
        self._t: list[float] = []
        self._rows: dict[str, list[list[float]]] = {inst: [] for inst, *_ in self._chans}
        self.result: RunResult | None = None

    def sample(self, t: float, k: int) -> None:
        self._t.append(t)
        for inst, _names, buf, idx, xbuf, xidx in self._chans:
            self._rows[inst].append([buf[i] for i in idx] + [xbuf[i] for i in xidx])

    def finish(self, result: RunResult) -> None:
        self.result = result
        self.t = np.asarray(self._t)
        self.data = {}
        for inst, names, *_ in self._chans:
            arr = np.asarray(self._rows[inst], float).reshape(len(self._t), len(names))
            self.data[inst] = {n: arr[:, j] for j, n in enumerate(names)}

    def __getitem__(self, instance: str) -> dict[str, np.ndarray]:
        return self.data[instance]
