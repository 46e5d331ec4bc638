"""Inputs driven from a CSV table, with the semantics of fmpy's ``input`` (``fmpy.simulation.Input``).

A table is a CSV file: a header row, the first column ``time`` [s], one column per input named
by the variable (``instance.variable``, or the plain variable name where the run file names the
instance), numbers in every cell (``true``/``false`` for Booleans too). Times never decrease;
a time given twice is a step: the later row holds from that time on.

At a communication point t the input gets (as fmpy applies it at a communication point, after
an event):

* before the first row the first value, after the last row the last one;
* a continuous Real input the linear interpolation between the rows around t (at a repeated
  time, the value after the step);
* every other input (a discrete or tunable Real, Integer, Enumeration, Boolean) the value of the
  last row at or before t (held).

Times are compared as fmpy does, equal within a relative 1e-9 (``math.isclose``). While a run
settles (``start = "settle"``, before its clock starts) the inputs keep the first row's values.
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError

_WORDS = {"true": 1.0, "false": 0.0}


@dataclass(frozen=True)
class Table:
    """A read and checked table: ``times`` [s] and the value column of every named input."""

    file: Path
    times: list[float]
    columns: dict[str, list[float]]


def read_table(file: Path) -> Table:
    """Read ``file``; every problem is one :class:`UserError` line naming the file, line and column."""
    header, rows = _rows(file)
    values: list[list[float]] = [[] for _ in header]
    for line, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise UserError(f"{file} line {line}: {len(row)} values for {len(header)} columns")
        for c, cell in enumerate(row):
            values[c].append(_number(cell, f"{file} line {line}, column {header[c]!r}"))
    times = values[0]
    for i in range(1, len(times)):
        if times[i] < times[i - 1]:
            raise UserError(f"{file} line {i + 2}: time {times[i]:g} s is before the row above ({times[i - 1]:g} s)")
    return Table(file, times, dict(zip(header[1:], values[1:])))


def _rows(file: Path) -> tuple[list[str], list[list[str]]]:
    """(checked header, the rows after it) of the CSV ``file``, blank rows left out."""
    if not file.is_file():
        raise UserError(f"input table not found: {file}")
    try:
        with open(file, newline="") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise UserError(f"{file}: cannot read the table ({e})") from None
    if not rows:
        raise UserError(f"{file}: empty (a header 'time,<input>,...' and at least one row are needed)")
    header = [h.strip() for h in rows[0]]
    if header[0] != "time" or len(header) < 2:
        raise UserError(f"{file}: the header must be 'time' and then one column per input, got {','.join(header)!r}")
    if len(set(header)) != len(header):
        raise UserError(f"{file}: a column appears twice in the header")
    if len(rows) < 2:
        raise UserError(f"{file}: no rows after the header")
    return header, rows[1:]


def _number(cell: str, where: str) -> float:
    """A cell's finite number (``true``/``false``: 1/0); ``where`` names the cell in the error."""
    text = cell.strip()
    try:
        x = _WORDS[text.lower()] if text.lower() in _WORDS else float(text)
    except ValueError:
        raise UserError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise UserError(f"{where}: {text!r} is not finite")
    return x


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b)


class TableInput:
    """One input's column of a table: ``self(t, base)`` is its value at t (``base`` is not used:
    the table replaces the input's value). ``held``: the last row at or before t, else
    interpolated linearly."""

    def __init__(self, times: list[float], values: list[float], held: bool):
        self.times, self.values, self.held = times, values, held

    def _after(self, t: float) -> int:
        """The index of the last row at or before t (-1: before the first row)."""
        i = bisect.bisect_right(self.times, t) - 1
        while i + 1 < len(self.times) and _close(self.times[i + 1], t):
            i += 1
        return i

    def __call__(self, t: float, base: float = 0.0) -> float:
        ts, vs = self.times, self.values
        i = self._after(t)
        if i < 0:
            return vs[0]
        if self.held or i == len(ts) - 1 or _close(ts[i], t):
            return vs[i]
        w0 = (ts[i + 1] - t) / (ts[i + 1] - ts[i])
        return w0 * vs[i] + (1 - w0) * vs[i + 1]

    def next_change(self, t: float) -> float:
        """The first row time after t (where the value may change form); inf when none."""
        j = bisect.bisect_right(self.times, t)
        while j < len(self.times) and _close(self.times[j], t):
            j += 1
        return self.times[j] if j < len(self.times) else math.inf

    def terms_over(self, t0: float, t1: float) -> list[tuple] | None:
        """``[("set", value)]`` where the value is one constant for every t0 <= t <= t1, else None
        (the program of :meth:`.events.InputManipulator.terms_over`)."""
        i0, i1 = self._after(t0), self._after(t1)
        if i0 != i1:
            return None
        v = self(t0)
        if not self.held and 0 <= i0 < len(self.times) - 1 and self.values[i0 + 1] != self.values[i0]:
            return None  # a sloped segment
        return [("set", v)]
