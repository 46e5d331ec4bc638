"""Rows of the validation report: a printed value of a document beside ours.

A machine folder's ``literature.toml`` lists what its document prints (``[document]``: the title,
the short citation, which quantity sets compute ours; ``[[value]]``: ``key`` (the quantity),
``place`` (equation, table or figure and the section), ``what``, ``printed`` (a number, a string
holding the number as printed so its digits count, a list, or ``{file, at, index}`` pointing at a
value the machine's data already holds; a list may mix both), ``unit``, and, where ours is not within 1 %, ``reason`` and ``cause``, one of :data:`CAUSES`).

Verdicts: ``within 1 %`` when the largest relative difference of the entries is at most 1 % or
ours, rounded to the printed digits, is the printed number; ``within 5 %``; ``off``; and ``not
produced`` where the quantity set does not compute the key (the reason says why). A row that is
not within 1 % and has no reason is reported as such (``missing reason``), never hidden.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

import numpy as np

LITERATURE = "literature.toml"
VERDICTS = ("within 1 %", "within 5 %", "off", "not produced")
#: what a reason puts a difference down to (``cause`` of a ``[[value]]``)
CAUSES = {
    "slip": "a slip or inconsistency of the document, shown against the rest of it",
    "rounding": "the document's precision: its rounding, or a value read off its figure",
    "measurement": "a measurement on the real machine, against the model",
    "definition": "a quantity the document defines or obtains differently",
    "model": "a model choice of ours, stated",
    "open": "not explained yet",
}


@dataclass(frozen=True)
class Printed:
    """A printed value: its entries (real, or complex such as a pole "-0.539+0.4908j") and the
    decimals each part was printed with (None: given as a float, digits unknown)."""

    values: tuple[float | complex, ...]
    decimals: tuple[tuple[int | None, int | None], ...]
    text: str


@dataclass
class Row:
    document: str
    key: str
    place: str
    what: str
    printed: Printed
    unit: str = ""
    ours: tuple[float | complex, ...] | None = None
    reason: str = ""
    cause: str = ""
    note: str = ""  # what ours is where the key's computation says (e.g. the method), optional
    extra: dict = field(default_factory=dict)

    @property
    def absolute(self) -> bool:
        """Compared absolutely: every printed entry is 0 (a bound such as "all poles in the left half plane")."""
        return all(p == 0 for p in self.printed.values)

    @property
    def difference(self) -> float | None:
        """Largest relative difference of the entries |ours - printed| / |printed| (signed for real
        entries; entries printed as 0 count absolutely)."""
        if self.ours is None:
            return None
        diffs = [abs(o - p) / abs(p) if p else abs(o - p) for o, p in zip(self.ours, self.printed.values)]
        signs = [1.0 if (o - p).real >= 0 else -1.0 for o, p in zip(self.ours, self.printed.values)]
        k = max(range(len(diffs)), key=lambda i: diffs[i])
        return signs[k] * diffs[k] if all(isinstance(p, float) for p in self.printed.values) else diffs[k]

    @property
    def verdict(self) -> str:
        if self.ours is None:
            return "not produced"
        if _as_printed(self.ours, self.printed) or abs(self.difference or 0.0) <= 0.01:
            return "within 1 %"
        return "within 5 %" if abs(self.difference or 0.0) <= 0.05 else "off"

    @property
    def explained(self) -> bool:
        """Within 1 %, or a reason with a cause other than ``open``."""
        return self.verdict == "within 1 %" or (bool(self.reason.strip()) and self.cause not in ("", "open"))


def _as_printed(ours: tuple[float | complex, ...], printed: Printed) -> bool:
    """Ours rounded to the printed decimals is the printed number (every part of every entry)."""

    def same(o: float, p: float, d: int | None) -> bool:
        return d is not None and math.isfinite(o) and round(o, d) == round(p, d)

    return all(
        same(o.real, p.real, dr) and (p.imag == 0 and isinstance(p, float) or same(o.imag, p.imag, di))
        for o, p, (dr, di) in zip((complex(x) for x in ours), printed.values, printed.decimals)
    )


def _decimals(text: str) -> int | None:
    exp = Decimal(text).as_tuple().exponent
    return -exp if isinstance(exp, int) else None


def _number(x) -> tuple[complex, tuple[int | None, int | None]]:
    """A printed entry: a float (digits unknown), or a string: "0.38", "1.8e6", "-0.539+0.4908j"."""
    if isinstance(x, str):
        t = x.replace(" ", "")
        if t.endswith("j"):
            k = max(t.rfind("+"), t.rfind("-"))
            if k <= 0:
                raise ValueError(f"not a complex number: {x!r}")
            re_t, im_t = t[:k], t[k:-1]
            return complex(float(re_t), float(im_t)), (_decimals(re_t), _decimals(im_t))
        d = _decimals(t)
        return float(t), (d, d)
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"not a number: {x!r}")
    return float(x), (None, None)


def _lookup(folder: Path, ref: dict):
    with open(folder / ref["file"], "rb") as fh:
        v = tomllib.load(fh)
    for part in _split_at(ref["at"]):
        v = v[part]
    return v[ref["index"]] if "index" in ref else v


def _split_at(at: str) -> list[str]:
    """``published."Design A".stable_k`` -> [published, Design A, stable_k]."""
    parts, cur, quoted = [], "", False
    for ch in at:
        if ch == '"':
            quoted = not quoted
        elif ch == "." and not quoted:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return parts + [cur]


def printed_value(folder: Path, raw) -> Printed:
    """The printed value of one ``[[value]]`` entry (see the module docstring)."""
    if isinstance(raw, dict):
        raw = _lookup(folder, raw)
    items = [_lookup(folder, x) if isinstance(x, dict) else x for x in (raw if isinstance(raw, list) else [raw])]
    nums = [_number(x) for x in items]
    text = ", ".join(str(x) if not isinstance(x, float) else f"{x:g}" for x in items)
    return Printed(tuple(v for v, _ in nums), tuple(d for _, d in nums), text)


@dataclass(frozen=True)
class Literature:
    """One machine folder's ``literature.toml``."""

    folder: Path
    document: str
    title: str
    sets: tuple[str, ...]
    settings: dict
    rows: list[Row]


def read_literature(folder: Path) -> Literature:
    f = folder / LITERATURE
    with open(f, "rb") as fh:
        d = tomllib.load(fh)
    doc = d["document"]
    rows = []
    for v in d.get("value", []):
        try:
            p = printed_value(folder, v["printed"])
        except (KeyError, ValueError, TypeError) as e:
            raise ValueError(f"{f}: value {v.get('key', '?')!r}: bad printed value ({e})") from None
        cause = v.get("cause", "")
        if cause and cause not in CAUSES:
            raise ValueError(f"{f}: value {v['key']!r}: cause {cause!r} is none of {', '.join(CAUSES)}")
        rows.append(
            Row(
                doc["short"],
                v["key"],
                v["place"],
                v["what"],
                p,
                v.get("unit", ""),
                reason=v.get("reason", ""),
                cause=cause,
            )
        )
    settings = {k: val for k, val in doc.items() if k not in ("short", "title", "sets")}
    return Literature(folder, doc["short"], doc["title"], tuple(doc["sets"]), settings, rows)


def nearest(pool: list, printed: tuple) -> tuple:
    """Each printed entry's own nearest value of ``pool`` (an assignment: no value used twice,
    the sum of distances least); complex where printed complex, else the real part."""
    from scipy.optimize import linear_sum_assignment

    P = np.array([complex(x) for x in pool])
    cost = np.abs(np.array(printed, complex)[:, None] - P[None, :])
    rows, cols = linear_sum_assignment(cost)
    got = dict(zip(rows.tolist(), cols.tolist()))
    return tuple(complex(P[got[i]]) if isinstance(p, complex) else float(P[got[i]].real) for i, p in enumerate(printed))


def fill(rows: list[Row], ours: dict[str, object]) -> None:
    """Put our values into the rows of their keys: a number or a sequence matched entry by
    entry; a set of complex numbers (a frozenset: poles) matched to each printed entry by the
    nearest one; either may come as (value, note)."""
    for r in rows:
        if r.key not in ours:
            continue
        v = ours[r.key]
        if isinstance(v, tuple) and len(v) == 2 and isinstance(v[1], str):
            v, r.note = v
        if isinstance(v, frozenset):
            r.ours = nearest(sorted(v, key=lambda z: (complex(z).real, complex(z).imag)), r.printed.values)
            continue
        vals = tuple(float(x) for x in (v if isinstance(v, (list, tuple)) else [v]))
        if len(vals) != len(r.printed.values):
            raise ValueError(f"{r.document} {r.key}: {len(vals)} values for {len(r.printed.values)} printed")
        r.ours = vals
