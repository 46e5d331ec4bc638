"""Designs and studies of a machine's data: ``design-servo``, ``design`` and ``benchmark`` (the robust-control benchmark problems reproduced)."""

from __future__ import annotations

import sys
from pathlib import Path

from ...models import machine
from ..engine.errors import UserError


def _design_servo(a) -> int:
    from ..amb.analysis.servo_design import design_servo

    m = machine(a.machine)
    out = Path(a.output) if a.output else m.folder / "servo.toml"
    try:
        d = design_servo(m, out)
    except (KeyError, ValueError) as e:  # missing settings, or no feasible design
        raise UserError(f"design-servo: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}") from None
    print(
        f"wrote {d['file']}: certified gamma {d['gamma']:.4g}, slowest pole {d['slowest_pole']:.4g} 1/s over the polytope"
    )
    return 0


def _design(a) -> int:
    from ..studies.design import design

    m = machine(a.machine, may_lack=("design",))
    try:
        d = design(m, a.output)
    except (KeyError, ValueError) as e:  # missing settings, or no design
        raise UserError(f"design: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}") from None
    figures = ", ".join(
        f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in d.items() if k not in ("file", "method")
    )
    print(f"wrote {d['file']} ({d['method']}): {figures}")
    return 0


def _benchmark(a) -> int:
    from ..studies import benchmark

    name = a.name
    module, folder = benchmark(name)
    m = machine(a.machine or folder)
    out = Path(a.output)

    def progress(row):
        print(f"  {row['label']}: {row['mcap']}", file=sys.stderr, flush=True)

    try:
        res = module.reproduce(m, out, fmi=a.fmi, progress=progress)
    except (KeyError, ValueError) as e:
        raise UserError(
            f"benchmark {name}: {e if isinstance(e, ValueError) else f'missing {e} in {m.folder}'}"
        ) from None
    print(module.format_report(res))
    print(f"picture          {', '.join(res['pictures'])}")
    print(f"results          {res['json']}")
    return 0


def _validate(a) -> int:
    from ..studies.validation.report import counts, figure_sections, measured_sections, validate, write
    from ..studies.validation.rows import VERDICTS

    def progress(what: str) -> None:
        print(f"  {what}", file=sys.stderr, flush=True)

    out = Path(a.output)
    try:  # the output folder first: a bad one is told before minutes of work
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".validate-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UserError(f"validate: cannot write to {out} ({e.strerror})") from None
    try:
        rows = validate(quick=a.quick, progress=None if a.quiet else progress)
    except (KeyError, ValueError) as e:
        raise UserError(f"validate: {e if isinstance(e, ValueError) else f'missing {e}'}") from None
    if not a.quick and not a.quiet:
        progress("the sensitivity measured by co-simulation")
    drawn = "" if a.quick else figure_sections(out, progress=None if a.quiet else progress)
    files = write(rows, out, a.quick, "\n\n".join(x for x in (measured_sections(a.quick), drawn) if x))
    print(f"{'document':<22} {'rows':>5} {'1 %':>5} {'5 %':>5} {'off':>5} {'not':>5}   explained by the document  open")
    for doc, c in counts(rows).items():
        total = sum(c[v] for v in VERDICTS)
        by_doc = sum(c[k] for k in ("slip", "rounding", "measurement", "definition"))
        print(
            f"{doc:<22} {total:>5} {c['within 1 %']:>5} {c['within 5 %']:>5} {c['off']:>5} "
            f"{c['not produced']:>5}   {by_doc:>25}  {c['open'] + c['missing reason']:>4}"
            + (f"  (model choice {c['model']})" if c["model"] else "")
        )
    print(f"report           {', '.join(str(f) for f in files)}")
    return 0


def add_validate(sub) -> None:
    va = sub.add_parser(
        "validate",
        help="every number of the source documents the shipped machines can produce, recomputed beside "
        "the printed value, with a verdict and the reason where they differ",
    )
    va.add_argument(
        "--quick",
        action="store_true",
        help="leave out the rows that need a co-simulation or an LMI solve, and the figures",
    )
    va.add_argument(
        "-o",
        "--output",
        default="validation",
        help="folder for validation.md, .csv, .json and figures/ (default: validation)",
    )
    va.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    va.set_defaults(func=_validate)


def add_design_servo(sub) -> None:
    ds = sub.add_parser(
        "design-servo",
        help="LMI H-infinity state feedback of a voltage-input machine (the MBC500) over its uncertainty polytope",
    )
    ds.add_argument("--machine", required=True, help="machine folder with plant data, [uncertainty], [lmi] and [servo]")
    ds.add_argument("-o", "--output", help="servo data file to write (default: the machine's servo.toml)")
    ds.set_defaults(func=_design_servo)


def add_design(sub) -> None:
    dg = sub.add_parser(
        "design",
        help="a benchmark machine's controller design from its data (two-loop H-infinity "
        "by mixsyn, or pole placement by Ackermann's formula), written as its design file",
    )
    dg.add_argument("--machine", required=True, help="machine folder with a [design] table in machine.toml")
    dg.add_argument("-o", "--output", help="design file to write (default: the machine's design file)")
    dg.set_defaults(func=_design)


def add_benchmark(sub) -> None:
    from ..studies import BENCHMARKS

    bm = sub.add_parser(
        "benchmark",
        help="reproduce a robust-control benchmark (Wie-Bernstein, Ackermann's examples, "
        "Lantto's H-infinity designs): designs, co-simulation, MCAPs, pictures, tables",
    )
    bm.add_argument("name", choices=sorted(BENCHMARKS), help="the benchmark")
    bm.add_argument(
        "-o", "--output", default="benchmark", help="folder for MCAPs, pictures and results (default: benchmark)"
    )
    bm.add_argument("--machine", help="machine folder (default: the shipped one of the benchmark)")
    bm.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our own FMUs")
    bm.set_defaults(func=_benchmark)
