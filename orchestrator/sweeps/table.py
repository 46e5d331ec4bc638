"""A sweep's results folder: the journal of finished points and the results table.

``points.jsonl`` gets one line per finished point as it arrives (flushed and synced), so a
killed sweep loses no finished point; ``sweep.json`` names the sweep (its digest) so a re-run
with the same file resumes from the journal and a different sweep is refused. ``results.parquet``
and ``results.csv`` are written from the journal, one row per point in index order (pyarrow);
entries starting with ``_`` (the analysis' sensitivity curves) stay in the journal only.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from ..engine.errors import UserError
from .spec import DRAW, Sweep

STATUS_COLUMNS = ("index", "status", "reason", "wall_time")


def claim_folder(folder: Path, ident: str, me: dict, what: str) -> None:
    """Make ``folder`` the results folder of ``me`` (its ``digest`` and ``what`` it is: a sweep, a
    tuning), written as ``ident`` in it; a folder of another one (another digest) is refused, so
    that nothing of it is overwritten."""
    if folder.exists() and not folder.is_dir():
        raise UserError(f"-o {folder}: exists and is not a folder (a {what} writes a results folder)")
    folder.mkdir(parents=True, exist_ok=True)
    file = folder / ident
    if file.is_file():
        other = json.loads(file.read_text())
        if other.get("digest") != me["digest"]:
            raise UserError(
                f"{folder} holds the results of another {what} ({other.get(what)}, digest "
                f"{other.get('digest')}; this one: {me['digest']}): choose another -o folder"
            )
    else:
        file.write_text(json.dumps(me, indent=1) + "\n")


def cut_torn_line(journal: Path) -> None:
    """Drop a last line of ``journal`` a killed process was writing (no newline yet), so that the
    next row starts a line of its own."""
    if not journal.is_file():
        return
    data = journal.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(journal, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)


class Results:
    """The results folder of one sweep."""

    def __init__(self, folder: Path | str, sweep: Sweep):
        self.folder = Path(folder)
        self.sweep = sweep
        self.journal = self.folder / "points.jsonl"
        claim_folder(
            self.folder,
            "sweep.json",
            {"sweep": str(sweep.file), "digest": sweep.digest, "points": len(sweep.points)},
            "sweep",
        )
        cut_torn_line(self.journal)

    def finished(self) -> dict[int, dict]:
        """The rows already in the journal, by point index (a line that does not parse is ignored)."""
        rows = {}
        if self.journal.is_file():
            for line in self.journal.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # the line a killed sweep was writing
                rows[int(row["index"])] = row
        return rows

    def append(self, row: dict) -> None:
        with open(self.journal, "a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def write_table(self) -> tuple[Path, Path]:
        """results.parquet and results.csv of every finished point, in index order."""
        import pyarrow as pa
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        rows = [r for _, r in sorted(self.finished().items())]
        names = ([DRAW] if any(DRAW in p for p in self.sweep.points) else []) + list(self.sweep.names)
        figures = sorted(
            {k for r in rows for k in r if not k.startswith("_")} - set(STATUS_COLUMNS) - set(names) - {"worker_pid"}
        )
        columns = ["index", *names, "status", "reason", "wall_time", *figures]
        table = pa.table({c: [r.get(c) for r in rows] for c in columns})
        pq.write_table(table, self.folder / "results.parquet")
        pacsv.write_csv(table, self.folder / "results.csv")
        return self.folder / "results.parquet", self.folder / "results.csv"
