"""``tune``: a controller design tuned over an uncertainty set, verified by co-simulation."""

from __future__ import annotations

import sys
from pathlib import Path

from ..engine.errors import EXIT_OK, EXIT_SIGINT, UserError
from .common import EXIT_CODES, external


def _tune(a) -> int:
    from ..tuning.execute import tune
    from ..tuning.spec import read_tune

    if a.workers is not None and a.workers < 1:
        raise UserError(f"--workers must be a positive number of processes, got {a.workers}")
    t = read_tune(a.tune, quick=a.quick)
    out = Path(a.output or (Path(a.tune).stem + ("_quick" if a.quick else "")))
    try:
        res = tune(
            t,
            out,
            scheduler=a.scheduler,
            workers=a.workers,
            verify_runs=not a.no_verify,
            progress=not a.quiet and sys.stderr.isatty(),
            external_fmus=a.allow_external_fmus,
            report=(lambda s: None) if a.quiet else (lambda s: print(s, file=sys.stderr, flush=True)),
        )
    except KeyboardInterrupt:
        print(
            f"amb-cosim: tuning interrupted; every evaluated candidate is in {out / 'candidates.jsonl'}: run the "
            f"same command again to resume",
            file=sys.stderr,
        )
        return EXIT_SIGINT
    for label, title in res["labels"].items():
        for speed, s in res["summaries"][label].items():
            z = s["zones"]
            print(
                f"{title:<24} {speed:>6} Hz  zones A/B/C/D/unstable {z['A']}/{z['B']}/{z['C']}/{z['D']}/{z['unstable']}"
                f"  worst sigma(S) {s['worst_peak']:.3f}  gain range {s['gain_low']:.3f}-{s['gain_high']:.3f}"
            )
    for label, v in res["verification"].items():
        st = v["status"]
        print(
            f"{res['labels'][label]:<24} co-simulated: "
            + ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in st.items())
        )
    print(f"result           {res['verdict']}")
    print(f"design           {res['design_file']} (FMU {res['fmu']}, run {res['run_file']})")
    print(f"report           {res['report']}")
    return EXIT_OK


def add_tune(sub) -> None:
    tu = sub.add_parser(
        "tune",
        help="tune a controller design over an uncertainty set (robust by construction, verified by co-simulation)",
        epilog=EXIT_CODES,
    )
    tu.add_argument("tune", help="tune file (TOML), e.g. models/lantto/tuning/eq34.toml")
    tu.add_argument("-o", "--output", help="results folder (default: the tune file's name); a re-run resumes")
    tu.add_argument("--workers", type=int, help="local worker processes (default: one per core; 1: no Dask)")
    tu.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
    tu.add_argument("--quick", action="store_true", help="the file's [quick] set and search: a check in seconds")
    tu.add_argument("--no-verify", action="store_true", help="leave out the co-simulation of the set")
    tu.add_argument("-q", "--quiet", action="store_true", help="no progress")
    external(tu)
    tu.set_defaults(func=_tune)
