"""The compiled loop's logged rows written as records of a caller's layout, in C.

An observer that turns every logged point into bytes (the MCAP recorder: one message record per
channel and point) describes one record as a template and where each point's items go; the
compiled loop's library (``fastpath.c``, ``fp_layout``) writes a block's records from its rows,
with the GIL released. Items are 8-byte values in the machine's byte order, little-endian on
every platform the compiled loop runs on (checked).
"""

from __future__ import annotations

import ctypes
import sys

import numpy as np

from .fastpath import library

VALUE, TIME, NANOSECONDS, COUNTER = 0, 1, 2, 3  # the kinds of item (see fastpath.c)


class RowLayout:
    """Records of ``template.dtype`` (packed): each a copy of ``template`` (one record) with a
    point's items put in at byte offsets: ``values`` [(offset, column of the row)], its time
    [s, double] at each of ``times``, its time in integer nanoseconds at each of
    ``nanoseconds``, and a 32-bit counter (the point's number from the first) at each of
    ``counters``."""

    def __init__(
        self,
        template: np.ndarray,
        values: list[tuple[int, int]],
        times: list[int],
        nanoseconds: list[int],
        counters: list[int],
    ):
        if sys.byteorder != "little":
            raise RuntimeError("row layouts are written little-endian only")
        lib = library()
        if lib is None:
            raise RuntimeError("the compiled loop's library is not available")
        self._lib = lib
        self.size = template.dtype.itemsize
        self._template = np.frombuffer(template.tobytes(), np.uint8)
        items = [(o, VALUE, c) for o, c in values] + [(o, TIME, 0) for o in times]
        items += [(o, NANOSECONDS, 0) for o in nanoseconds] + [(o, COUNTER, 0) for o in counters]
        self._at = np.array([o for o, _, _ in items], np.int64)
        self._kind = np.array([k for _, k, _ in items], np.int32)
        self._src = np.array([c for _, _, c in items], np.int64)

    def records(self, rows: np.ndarray, ts: np.ndarray, lts: np.ndarray, first: int) -> np.ndarray:
        """The records (bytes, points x size) of the ``rows`` (points x values, float64, C order),
        at times ``ts`` [s] and ``lts`` [ns], the counter starting at ``first``."""
        n = len(rows)
        rows = np.ascontiguousarray(rows, np.float64)
        ts = np.ascontiguousarray(ts, np.float64)
        lts = np.ascontiguousarray(lts, np.uint64)
        out = np.empty((n, self.size), np.uint8)
        self._lib.fp_layout(
            n,
            self.size,
            self._template.ctypes.data,
            len(self._at),
            self._at.ctypes.data,
            self._kind.ctypes.data,
            self._src.ctypes.data,
            rows.ctypes.data,
            rows.shape[1] if rows.ndim == 2 else 0,
            ts.ctypes.data,
            lts.ctypes.data,
            ctypes.c_uint(first & 0xFFFFFFFF),
            out.ctypes.data,
        )
        return out
