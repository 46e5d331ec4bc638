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


class Results:
    """The results folder of one sweep."""

    def __init__(self, folder: Path | str, sweep: Sweep):
        self.folder = Path(folder)
        self.sweep = sweep
        self.journal = self.folder / "points.jsonl"
        if self.folder.exists() and not self.folder.is_dir():
            raise UserError(f"-o {self.folder}: exists and is not a folder (a sweep writes a results folder)")
        self.folder.mkdir(parents=True, exist_ok=True)
        ident = self.folder / "sweep.json"
        me = {"sweep": str(sweep.file), "digest": sweep.digest, "points": len(sweep.points)}
        if ident.is_file():
            other = json.loads(ident.read_text())
            if other.get("digest") != sweep.digest:
                raise UserError(
                    f"{self.folder} holds the results of another sweep ({other.get('sweep')}, digest "
                    f"{other.get('digest')}; this one: {sweep.digest}): choose another -o folder"
                )
        else:
            ident.write_text(json.dumps(me, indent=1) + "\n")
        self._cut_torn_line()

    def _cut_torn_line(self) -> None:
        """Drop a last line a killed sweep was writing (no newline yet), so that the next row starts
        a line of its own; that point runs again."""
        if not self.journal.is_file():
            return
        data = self.journal.read_bytes()
        if data and not data.endswith(b"\n"):
            with open(self.journal, "r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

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
