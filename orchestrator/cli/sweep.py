"""``sweep``: a base run over a parameter set on Dask."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from ..engine.errors import EXIT_OK, EXIT_SIGINT, UserError
from ..engine.work_limits import SWEEP_POINTS
from .common import EXIT_CODES, external


def _sweep(a) -> int:
    from ..sweeps.execute import run_sweep
    from ..sweeps.spec import read_sweep

    sw = dataclasses.replace(read_sweep(a.sweep, a.max_points), external_fmus=a.allow_external_fmus)
    out = Path(a.output or Path(a.sweep).stem)
    if a.batch < 1:
        raise UserError(f"--batch must be a positive number of points per task, got {a.batch}")
    res = run_sweep(
        sw, out, scheduler=a.scheduler, workers=a.workers, progress=not a.quiet and sys.stderr.isatty(), batch=a.batch
    )
    st = res["status"]
    print(f"points           {res['points']} ({res['resumed']} from an earlier run, {res['run']} run now)")
    print(f"finished         {res['finished']}: " + ", ".join(f"{n} {s.replace('_', ' ')}" for s, n in st.items()))
    print(f"results          {res['parquet']}, {res['csv']}")
    for key in ("picture", "envelope"):
        if res[key]:
            print(f"picture          {res[key]}")
    if res["interrupted"]:
        print(
            f"amb-cosim: sweep interrupted: {res['finished']} of {res['points']} points finished; run the same "
            f"command again to resume",
            file=sys.stderr,
        )
        return EXIT_SIGINT
    return EXIT_OK


def add_sweep(sub) -> None:
    sw = sub.add_parser(
        "sweep", help="run a base run over a parameter set on Dask (local processes by default)", epilog=EXIT_CODES
    )
    sw.add_argument("sweep", help="sweep file (TOML), e.g. models/lantto/sweeps/gain.toml")
    sw.add_argument("-o", "--output", help="results folder (default: the sweep file's name); a re-run resumes")
    sw.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    sw.add_argument("--batch", type=int, default=1, help="points per Dask task (default 1; more for many short points)")
    sw.add_argument(
        "--max-points",
        type=int,
        default=SWEEP_POINTS,
        metavar="N",
        help=f"refuse a sweep of more points than N (default {SWEEP_POINTS:,})",
    )
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    external(sw)
    sw.set_defaults(func=_sweep)
