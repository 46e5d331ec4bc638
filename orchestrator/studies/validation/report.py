"""The validation report: every shipped machine folder with a ``literature.toml``, our values
computed by its quantity sets, written as a documentation page (Markdown), CSV and JSON.

``quick`` leaves out the sets that co-simulate (their rows read "not in --quick"), so the report
runs in a test; the full report is what the documentation shows.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path

from ....models import DATA
from . import amb_machine, benchmarks, figures
from .rows import CAUSES, LITERATURE, VERDICTS, Row, fill, read_literature

SETS: dict[str, Callable] = {**amb_machine.SETS, **benchmarks.SETS}
SLOW = amb_machine.SLOW | benchmarks.SLOW
QUICK_SKIPPED = "not in --quick"


def literature_folders(root: Path = DATA) -> list[Path]:
    return sorted(p.parent for p in root.glob(f"*/{LITERATURE}"))


def validate(quick: bool = False, folders: list[Path] | None = None, progress=None) -> list[Row]:
    """All rows, in the order of the documents and their literature files."""
    rows: list[Row] = []
    for folder in folders if folders is not None else literature_folders():
        lit = read_literature(folder)
        ours: dict = {}
        for name in lit.sets:
            if name not in SETS:
                raise ValueError(
                    f"{folder / LITERATURE}: unknown quantity set {name!r}; known: {', '.join(sorted(SETS))}"
                )
            if quick and name in SLOW:
                for r in lit.rows:
                    r.extra.setdefault("skipped", QUICK_SKIPPED)
                continue
            if progress:
                progress(f"{lit.document} ({folder.name}): {name}")
            ours.update(SETS[name](lit))
        fill(lit.rows, ours)
        for r in lit.rows:
            if r.key in ours:
                r.extra.pop("skipped", None)
        rows += lit.rows
    return rows


def counts(rows: list[Row]) -> dict[str, dict[str, int]]:
    """Per document: rows per verdict; of the rows not within 1 %, how many per cause, and how
    many have no reason or no cause (``missing reason``)."""
    out: dict[str, dict[str, int]] = {}
    for r in rows:
        c = out.setdefault(r.document, {v: 0 for v in VERDICTS} | {k: 0 for k in CAUSES} | {"missing reason": 0})
        c[r.verdict] += 1
        if r.verdict != "within 1 %" and not (r.ours is None and r.extra.get("skipped")):
            if r.reason.strip() and r.cause in CAUSES:
                c[r.cause] += 1
            else:
                c["missing reason"] += 1
    return out


def _fmt(x: float | complex) -> str:
    if isinstance(x, complex):
        return f"{_fmt(x.real)}{'+' if x.imag >= 0 else '-'}{_fmt(abs(x.imag))}j"
    if not math.isfinite(x):
        return "none"
    a = abs(x)
    return f"{x:.4g}" if a == 0 or 1e-3 <= a < 1e5 else f"{x:.3g}"


def _values(v) -> str:
    return ", ".join(_fmt(x) for x in v) if v is not None else ""


def _difference(r: Row) -> str:
    d = r.difference
    if d is None:
        return ""
    if r.verdict == "within 1 %" and abs(d) > 0.01:
        return "to the printed digits"
    return f"{d:+.4g} (absolute)" if r.absolute else f"{100 * d:+.1f} %"


def markdown(rows: list[Row], quick: bool) -> str:
    """The page: a summary of the counts, then one table per document."""
    lines = [
        "| document | rows | " + " | ".join(VERDICTS) + " | " + " | ".join(CAUSES) + " | no reason |",
        "|---" * (3 + len(VERDICTS) + len(CAUSES)) + "|",
    ]
    for doc, c in counts(rows).items():
        cells = [doc, str(sum(c[v] for v in VERDICTS))] + [str(c[k]) for k in (*VERDICTS, *CAUSES, "missing reason")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Causes of the rows not within 1 %: " + "; ".join(f"*{k}*: {v}" for k, v in CAUSES.items()) + "."]
    if quick:
        lines += ["", "*Quick report: the rows that need a co-simulation are left out.*"]
    for doc in counts(rows):
        lines += [
            "",
            f"### {doc}",
            "",
            "| place | what | printed | ours | difference | verdict | cause | reason |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in (r for r in rows if r.document == doc):
            unit = f" {r.unit}" if r.unit else ""
            ours = _values(r.ours) + (unit if r.ours is not None else "")
            if r.note:
                ours += f" ({r.note})"
            why, cause = r.reason, (r.cause if r.verdict != "within 1 %" else "")
            if r.ours is None and r.extra.get("skipped"):
                why, cause = r.extra["skipped"], ""
            cells = [r.place, r.what, r.printed.text + unit, ours, _difference(r), r.verdict, cause, why]
            lines.append("| " + " | ".join(c.replace("|", "/").replace("\n", " ") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _plain(v) -> list:
    return [[x.real, x.imag] if isinstance(x, complex) else x for x in v]


def measured_sections(quick: bool, folders: list[Path] | None = None) -> str:
    """The measurements beside the linear analysis (Markdown, full report only): the sensitivity
    measured by co-simulation for every document whose settings name a run for it."""
    if quick:
        return ""
    parts = []
    for folder in folders if folders is not None else literature_folders():
        lit = read_literature(folder)
        text = amb_machine.measured_sensitivity(lit)
        if text:
            parts.append(f"### {lit.document}: the sensitivity measured\n\n{text}")
    return "\n".join(parts)


def figure_sections(out: Path, folders: list[Path] | None = None, progress=None) -> str:
    """Draw every document's figures into ``out`` / figures (Markdown linking them, by document)."""
    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    parts = []
    for f in folders if folders is not None else literature_folders():
        lit = read_literature(f)
        drawn = []
        for name in lit.sets:
            if name in figures.FIGURES:
                if progress:
                    progress(f"{lit.document} ({f.name}): figures of {name}")
                drawn += figures.FIGURES[name](lit, folder)
        if drawn:
            parts.append(
                f"### {lit.document}: figures\n\n"
                + "\n\n".join(f"![{path.stem}](figures/{path.name})\n\n*{caption}*" for path, caption in drawn)
            )
    return "\n\n".join(parts)


def write(rows: list[Row], out: Path, quick: bool, sections: str = "") -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    md, cs, js = out / "validation.md", out / "validation.csv", out / "validation.json"
    md.write_text(markdown(rows, quick) + ("\n" + sections if sections else ""))
    with open(cs, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["document", "place", "what", "key", "printed", "ours", "unit", "difference", "verdict", "cause", "reason"]
        )
        for r in rows:
            d = r.difference
            w.writerow(
                [
                    r.document,
                    r.place,
                    r.what,
                    r.key,
                    r.printed.text,
                    _values(r.ours),
                    r.unit,
                    "" if d is None else f"{d:.6g}",
                    r.verdict,
                    r.cause,
                    r.reason,
                ]
            )
    js.write_text(
        json.dumps(
            {
                "quick": quick,
                "counts": counts(rows),
                "rows": [
                    {
                        "document": r.document,
                        "place": r.place,
                        "what": r.what,
                        "key": r.key,
                        "printed": _plain(r.printed.values),
                        "ours": None if r.ours is None else _plain(r.ours),
                        "unit": r.unit,
                        "difference": r.difference,
                        "verdict": r.verdict,
                        "cause": r.cause,
                        "reason": r.reason,
                        "note": r.note,
                    }
                    for r in rows
                ],
            },
            indent=1,
            allow_nan=False,
            default=lambda x: None,
        )
    )
    return [md, cs, js]
