"""Verification by co-simulation: the base run of a tune file swept over the set's points with
the starting design and with the tuned one (the sweep machinery: Dask, the journal, the
verdicts ``ok`` / ``limit_cycle`` / ``diverged`` / ``failed``, the peaks), every point with the
``[verify]`` parameters (e.g. the saturating actuator instead of the linearized one)."""

from __future__ import annotations

from pathlib import Path

from ..sweeps.execute import run_sweep
from ..sweeps.spec import Sweep
from .spec import Tune


def verification_sweep(tune: Tune, run: Path, extra: dict | None = None, keep: frozenset = frozenset()) -> Sweep:
    """The sweep of ``run`` over the set's points with the ``[verify]`` values (and ``extra``:
    {name: value} every point takes too)."""
    v = tune.doc.verify
    fixed = {**v.parameters, **(extra or {})}
    points = [{**p, **fixed} for p in tune.points]
    names = list(dict.fromkeys([*(k for p in tune.points for k in p), *fixed]))
    return Sweep(
        file=tune.file,
        run=run,
        names=names,
        points=points,
        peak=list(v.peak),
        saturation_time=list(v.saturation_time),
        keep_mcap=keep,
        native=v.native,
    )


def verify(
    tune: Tune,
    runs: dict[str, tuple[Path, dict]],
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    external_fmus: bool = False,
) -> dict[str, dict]:
    """{label: the sweep's summary and rows} for each of ``runs`` ({label: (run file, extra
    values)}), each into ``out / "verify_<label>"``; the first point's recording kept (the
    report's hammer response)."""
    import dataclasses

    from ..sweeps.table import Results

    out_all = {}
    for label, (run, extra) in runs.items():
        sweep = dataclasses.replace(verification_sweep(tune, run, extra, frozenset({0})), external_fmus=external_fmus)
        folder = out / f"verify_{label}"
        summary = run_sweep(sweep, folder, scheduler=scheduler, workers=workers, progress=progress)
        rows = [r for _, r in sorted(Results(folder, sweep).finished().items())]
        out_all[label] = {**summary, "rows": rows, "folder": folder}
    return out_all
