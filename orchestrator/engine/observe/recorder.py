"""In-memory recording of a run (numpy arrays), for analysis scripts, tests and benchmarks."""

from __future__ import annotations

from typing import Any

import numpy as np

from .mcap_log import channel_columns
from .observer import Observer, RunInfo, RunResult


class MemoryRecorder(Observer):
    """Keeps every logged sample: ``rec[instance][variable]`` -> array, ``rec.t`` -> times [s].

    Points of the Python loop arrive one by one (``sample``), blocks of the compiled loop as rows
    (``sample_rows``); both are kept in time order as float64 arrays, the same values either way.
    """

    records = True

    def start(self, run: RunInfo) -> None:
        self._chans: list[tuple[str, list[str], Any, list[int], Any, list[int]]] = [
            (ch.instance, ch.names + ch.extra_names, ch.buffer, ch.index, ch.extra_buffer, ch.extra_index)
            for ch in run.channels
        ]
        self._t: list[float] = []
        self._rows: dict[str, list[list[float]]] = {inst: [] for inst, *_ in self._chans}  # points not yet in a block
        self._blocks: dict[str, list[np.ndarray]] = {inst: [] for inst, *_ in self._chans}
        self._columns: list[np.ndarray] | None = None  # each channel's columns in the compiled loop's rows
        self.result: RunResult | None = None

    def sample(self, t: float, k: int) -> None:
        self._t.append(t)
        for inst, _names, buf, idx, xbuf, xidx in self._chans:
            self._rows[inst].append([buf[i] for i in idx] + [xbuf[i] for i in xidx])

    def sample_rows(self, ts, ks, rows, column) -> None:
        """A block of the compiled loop's logged points (see :class:`.observer.Observer`)."""
        if self._columns is None:
            self._columns = [channel_columns(column, *ch[2:]) for ch in self._chans]
        self._flush()
        self._t.extend(np.asarray(ts, float).tolist())
        for (inst, *_), cols in zip(self._chans, self._columns):
            self._blocks[inst].append(rows[:, cols].astype(float))  # (a copy: the loop reuses its rows)

    def _flush(self) -> None:
        """The points sampled one by one so far, as one block per channel."""
        for inst, names, *_ in self._chans:
            if self._rows[inst]:
                rows = self._rows[inst]
                self._blocks[inst].append(np.asarray(rows, float).reshape(len(rows), len(names)))
                self._rows[inst] = []

    def finish(self, result: RunResult) -> None:
        self.result = result
        self._flush()
        self.t = np.asarray(self._t)
        self.data = {}
        for inst, names, *_ in self._chans:
            blocks = self._blocks[inst]
            arr = np.concatenate(blocks) if blocks else np.zeros((0, len(names)))
            self.data[inst] = {n: arr[:, j] for j, n in enumerate(names)}

    def __getitem__(self, instance: str) -> dict[str, np.ndarray]:
        return self.data[instance]
