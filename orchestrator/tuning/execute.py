"""``tune``: a tune file's search, its result written as a design, an FMU and a run file, the
before/after figures of every point, the co-simulation of both designs over the set, the report.

A tuning folder holds (all in ``out``)::

    tune.json            what the folder is (the tune file, its digest)
    candidates.jsonl     every evaluated candidate, as it arrives (the search resumes from it)
    candidates.csv       the same as a table
    <name>.toml          the tuned design, a table of the machine's controllers.toml format
    <name>.fmu           it as a controller FMU (inputs y_<channel> [m], outputs i_ref_<channel> [A])
    <name>_run.toml      the base run with that FMU swapped in
    points.csv           every point's figures before and after
    verify_start/, verify_tuned/   the co-simulation sweeps of the starting and the tuned design
    report.md, *.png     the report
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from ...components.analysis.loop_set import LoopSet
from ...components.controllers.tunable import parameter_values, with_values
from ..amb.analysis.analyze import loop_from_run
from ..engine.errors import UserError
from ..sweeps.analysis import instance_parameters
from ..sweeps.execute import dask_client
from ..sweeps.table import claim_folder
from .objective import FREQUENCIES_HZ, Problem
from .search import Evaluator, Journal, differential_evolution
from .spec import Tune

#: the stage of the tune file's own constraints
MAIN = "tuned"


def _folder(out: Path, tune: Tune) -> None:
    claim_folder(out, "tune.json", {"tuning": str(tune.file), "digest": tune.digest, "quick": tune.quick}, "tuning")


def base_of(tune: Tune, external_fmus: bool = False) -> tuple[dict, dict]:
    """(the controller instance's parameters that select the starting design, the base loop's
    description): the design must be one of the machine's controllers."""
    _, _, desc = loop_from_run(tune.run, external_fmus=external_fmus)
    if desc["design_table"] is None:
        raise UserError(
            f"{tune.file}: the run's controller is an exported FMU; tuning starts from a design of the machine"
        )
    select = {desc["controller_instance"]: {"design": tune.doc.design}}
    try:
        _, _, desc = loop_from_run(tune.run, parameters=select, external_fmus=external_fmus)
    except UserError as e:
        raise UserError(f"{tune.file}: design = {tune.doc.design!r}: {e}") from None
    return select, desc


def loop_set(tune: Tune, select: dict, external_fmus: bool = False, report=None) -> LoopSet:
    """The loops of the set's points (each with the starting design)."""
    loops, omegas, gains = [], [], []
    t0 = time.perf_counter()
    for k, point in enumerate(tune.points):
        pars = instance_parameters(point)
        for inst, vals in select.items():
            pars.setdefault(inst, {}).update(vals)
        loop, gain, desc = loop_from_run(tune.run, parameters=pars, external_fmus=external_fmus)
        loops.append(loop)
        omegas.append(desc["omega"])
        gains.append(gain)
        if report and (k + 1) % 50 == 0:
            report(f"set: {k + 1}/{len(tune.points)} loops built ({time.perf_counter() - t0:.0f} s)")
    return LoopSet(loops, omegas, gains, 2 * np.pi * FREQUENCIES_HZ)


def _checked_table(tune: Tune, table: dict) -> dict:
    """The starting design's table with the tune file's ``[start]`` values; every tunable must be
    a number of the design."""
    have = parameter_values(table)
    missing = [n for n in tune.doc.tunables if n not in have]
    if missing:
        raise UserError(
            f"{tune.file}: tunables: design {tune.doc.design!r} has no parameter {missing[0]!r}; its parameters: "
            f"{', '.join(have)}"
        )
    return with_values(table, dict(tune.doc.start))


def _problem(tune: Tune, loops: LoopSet, table: dict, constraints=None) -> Problem:
    doc = tune.doc
    return Problem(loops, table, dict(doc.tunables), dict(doc.goal), constraints or doc.constraints)


def search_all(
    tune: Tune,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    external_fmus: bool = False,
    report=lambda s: print(s, file=sys.stderr),
) -> dict:
    """The search of a tune file into ``out`` (resuming what it holds): the main stage under the
    file's constraints, then one stage per trade-off level. Returns the stages' best rows, the
    starting design's row, the problem and what the search cost."""
    select, desc = base_of(tune, external_fmus)
    table = _checked_table(tune, desc["design_table"])
    _folder(out, tune)
    report(f"set: {len(tune.points)} points, building their loops")
    loops = loop_set(tune, select, external_fmus, report)
    problem = _problem(tune, loops, table)
    x0 = problem.unit(parameter_values(table))
    journal = Journal(out / "candidates.jsonl")
    local = scheduler is None and (workers or 0) == 1
    client, cluster = (None, None) if local else dask_client(scheduler, workers)
    chunks = 1 if client is None else 2 * max(1, len(client.scheduler_info()["workers"]))
    stages: list[dict] = []
    cost = {"evaluations": 0, "replayed": 0, "seconds": 0.0}
    main, search = tune.doc.constraints, tune.doc.search

    def level(kind: str, r: float):
        return (f"{kind}: gain range {1 / r:.3g}-{r:g}", (1 / r, r), main.model_copy(update={"gain_range": [1 / r, r]}))

    levels = [level("continuation", r) for r in sorted(search.continuation)]
    levels.append((MAIN, tuple(main.gain_range) if main.gain_range else None, main))
    levels += [level("trade-off", r) for r in sorted(search.tradeoff, reverse=True)]
    start_row = None
    x = x0
    try:
        for stage, r, cons in levels:
            prob = problem if stage == MAIN else _problem(tune, loops, table, cons)
            ev = Evaluator(prob, journal, stage, client, chunks)
            if start_row is None:
                start_row = Evaluator(problem, journal, MAIN).rows([x0])[0]
            stage_search = search
            if stage != MAIN and search.stage_generations:
                stage_search = search.model_copy(update={"generations": search.stage_generations})
            best = differential_evolution(prob, stage_search, ev, x, report)
            stages.append({"stage": stage, "gain_range": r, "best": best, "evaluations": ev.evaluated + ev.replayed})
            x = np.asarray(best["x"])
            cost["evaluations"] += ev.evaluated
            cost["replayed"] += ev.replayed
            cost["seconds"] += ev.seconds
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return {
        "stages": stages,
        "start": start_row,
        "problem": problem,
        "x0": x0,
        "desc": desc,
        "select": select,
        "cost": cost,
    }


def tune(
    tune: Tune,
    out: Path | str,
    scheduler: str | None = None,
    workers: int | None = None,
    verify_runs: bool = True,
    progress: bool = True,
    external_fmus: bool = False,
    report=lambda s: print(s, file=sys.stderr),
) -> dict:
    """The whole tuning into ``out`` (see the module docstring); returns what the report shows."""
    from ...components.controllers.position import ControllerDesign
    from . import report as rp
    from .result import write_designs, write_fmu, write_run
    from .verify import verify

    t0 = time.perf_counter()
    out = Path(out)
    found = search_all(tune, out, scheduler, workers, external_fmus, report)
    problem, desc = found["problem"], found["desc"]
    best = next(st["best"] for st in found["stages"] if st["stage"] == MAIN)
    name = tune.name
    start_name = tune.doc.design
    x = np.asarray(best["x"])
    verdict = _verdict(found["start"], best)
    report(f"result: {verdict}")
    tuned_table = problem.table(x)
    tuned_table["description"] = f"{tuned_table.get('description', start_name)}, tuned over an uncertainty set"
    designs = {
        "start": ControllerDesign.from_dict(start_name, problem.design),
        "tuned": ControllerDesign.from_dict(name, tuned_table),
    }
    labels = {"start": f"{start_name} (start)", "tuned": f"{name} (tuned)"}
    report("figures of every point before and after")
    rows = rp.point_rows(problem, designs, tune.points)
    summaries = {label: rp.summary(rows, label) for label in designs}
    design_file = write_designs(
        Path(desc["system"]),
        tuned_table,
        name,
        out / "controllers.toml",
        f"{name}: {start_name} tuned by `amb-cosim tune {tune.file.name}`\n{verdict}",
    )
    report(f"building the controller FMU with {name}")
    fmu = write_fmu(Path(desc["system"]), design_file, out, tune.doc.verify.native)
    run_file = write_run(tune.run, desc["controller_instance"], fmu, name, out / f"{name}_run.toml")
    verification: dict = {}
    hammer = None
    if verify_runs:
        report("verification: the set co-simulated with the starting and the tuned design")
        start_sel = {f"{inst}.{k}": v for inst, vals in found["select"].items() for k, v in vals.items()}
        swept = verify(
            tune,
            {"start": (tune.run, start_sel), "tuned": (run_file, {})},
            out,
            scheduler,
            workers,
            progress,
            external_fmus,
        )
        verification = _verified(rows, swept)
        hammer = rp.hammer_picture(
            {labels[lb]: swept[lb]["folder"] / "mcap" / "point_0.mcap" for lb in swept},
            out / "hammer.png",
            "the first point of the set co-simulated with each design (its values: points.csv, index 0)",
        )
    journal = Journal(out / "candidates.jsonl").rows
    _write_tables(out, journal_rows=journal, rows=rows)
    tradeoff = [
        (*st["gain_range"], st["best"]["sensitivity_peak"] if st["best"]["feasible"] else None, st["evaluations"])
        for st in found["stages"]
        if st["gain_range"] is not None and not st["stage"].startswith("continuation")
    ]
    tradeoff = sorted(tradeoff, key=lambda t: (t[1], -t[0])) if len(tradeoff) > 1 else []
    rp.envelope_picture(rows, labels, out / "envelope.png")
    nominal, gain, _ = loop_from_run(tune.run, parameters=found["select"], external_fmus=external_fmus)
    gnd = rp.nominal_gnd(nominal, gain, designs, sorted({r["start.speed_Hz"] for r in rows}), out)
    if tradeoff:
        rp.tradeoff_picture([(hi, v) for _, hi, v, _ in tradeoff], out / "tradeoff.png")
    ctx = {
        "tune": tune,
        "labels": labels,
        "start_name": start_name,
        "verdict": verdict,
        "summaries": summaries,
        "start_values": problem.values(found["x0"]),
        "tuned_values": problem.values(x),
        "tradeoff": tradeoff,
        "verification": verification,
        "hammer": hammer,
        "gnd": gnd,
        "cost": found["cost"],
        "journal_rows": len(journal),
        "wall": time.perf_counter() - t0,
        "design_file": design_file,
        "fmu": fmu,
        "run_file": run_file,
    }
    (out / "report.md").write_text(rp.markdown(ctx))
    return {**ctx, "rows": rows, "best": best, "start": found["start"], "report": out / "report.md"}


def _verdict(start: dict, best: dict) -> str:
    """One sentence on the search's result (``start``, ``best``: journal rows)."""
    if not best["feasible"]:
        return (
            f"no candidate met every constraint at every point (the least violation {best['violation']:.3g}); "
            "the design written is that candidate"
        )
    if start["feasible"]:
        return (
            f"every point meets the constraints; worst-case sigma(S) {start['sensitivity_peak']:.3f} -> "
            f"{best['sensitivity_peak']:.3f} on the search grid"
        )
    return (
        "every point meets the constraints (the starting design did not); worst-case sigma(S) "
        f"{best['sensitivity_peak']:.3f} on the search grid"
    )


def _verified(rows: list[dict], swept: dict[str, dict]) -> dict[str, dict]:
    """Per design label, the co-simulations' counts per verdict and largest peak; each point's
    verdict and peaks added to its row (``<label>.cosim``, ``<label>.peak.*``)."""
    out = {}
    for label, res in swept.items():
        peaks = [max((v for k, v in r.items() if k.startswith("peak.")), default=0.0) for r in res["rows"]]
        out[label] = {"status": res["status"], "largest_peak": max(peaks, default=None)}
        for row, r in zip(rows, res["rows"]):
            row[f"{label}.cosim"] = r["status"]
            row.update({f"{label}.{k}": v for k, v in r.items() if k.startswith(("peak.", "saturation_time."))})
    return out


def _write_tables(out: Path, journal_rows: list[dict], rows: list[dict]) -> None:
    """candidates.csv (every evaluation) and points.csv (every point before and after)."""
    import csv

    for file, table in (("candidates.csv", journal_rows), ("points.csv", rows)):
        names = list(dict.fromkeys(k for r in table for k in r if not k.startswith("_") and k != "x"))
        with open(out / file, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=names, extrasaction="ignore")
            w.writeheader()
            w.writerows(table)
