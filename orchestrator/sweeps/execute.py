"""Run a sweep on Dask: a LocalCluster of processes by default, or an existing scheduler.

The client loads the base system once (building our FMUs into the cache as a run would, while
the worker processes start) and ships the FMU files' bytes to every worker once (``Client.scatter(..., broadcast=True)``); each
point then runs in a worker process with fresh FMU instances of those files (worker reuse with
clean instances: no rebuild, no process start per point; measured in benchmarks/sweep_speed.py).
A task runs ``batch`` points one after another (default 1; more where points are so short that
the scheduler's per-task cost matters, see benchmarks/sweep_speed.py). Finished rows go to the
journal as their task returns, with a progress bar and ETA; Ctrl-C cancels the rest, and the
table of the finished points is written either way. A re-run resumes.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
from pathlib import Path

from ..amb.runtime.extensions import amb_extensions
from ..engine.run import load
from .pictures import COLOURS, GAIN, axes_of, envelope_picture, gain_boundary, stability_map
from .point import configure, run_point
from .spec import Sweep
from .table import Results


def system_fmus(sweep: Sweep) -> dict[str, tuple[str, bytes]]:
    """{instance: (file name, bytes)} of the FMUs the base run's system uses (ours built if needed)."""
    cfg = configure(sweep.run, sweep.points[0] if sweep.points else {})
    cfg.native = cfg.native or sweep.native
    sim = load(cfg, extensions=amb_extensions(quiet=False), external_fmus=sweep.external_fmus)
    try:
        return {n: (i.path.name, i.path.read_bytes()) for n, i in sim.system.instances.items()}
    finally:
        sim.system.close()


def run_batch(
    run: str,
    points: list[tuple[int, dict, str | None]],
    peak: list[str],
    saturation: list[str],
    fmus: dict[str, tuple[str, bytes]],
    analysis: bool,
    external_fmus: bool = False,
) -> list[dict]:
    """The rows of several points (index, values, MCAP folder or None) run one after another in
    one task: fewer tasks for the scheduler where points are short."""
    return [
        run_point(run, i, values, peak, saturation, fmus, mcap, analysis, external_fmus) for i, values, mcap in points
    ]


def run_sweep(
    sweep: Sweep,
    out: Path | str,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    batch: int = 1,
) -> dict:
    """Run the points of ``sweep`` not yet in ``out``'s journal, ``batch`` points per Dask task;
    returns counts and the table's paths."""
    if batch < 1:
        raise ValueError(f"batch must be a positive number of points per task, got {batch}")
    results = Results(out, sweep)
    done = results.finished()
    todo = [i for i in range(len(sweep.points)) if i not in done]
    summary = {"points": len(sweep.points), "resumed": len(done), "run": 0, "interrupted": False}
    if todo:
        _run_points(sweep, results, todo, len(done), summary, scheduler, workers, progress, batch)
    summary.update(finish_sweep(sweep, results))
    return summary


def finish_sweep(sweep: Sweep, results: Results) -> dict:
    """What a sweep leaves of its finished points (the journal's rows): the counts per status,
    the table (Parquet and CSV) and the pictures; returns their counts and paths."""
    rows = results.finished()
    out: dict = {"status": {s: sum(1 for r in rows.values() if r["status"] == s) for s in COLOURS}}
    out["finished"] = len(rows)
    out["parquet"], out["csv"] = (str(p) for p in results.write_table())
    out.update(_pictures(sweep, results, [r for _, r in sorted(rows.items())]))
    return out


def dask_client(scheduler: str | None, workers: int | None):
    """(Dask client, the local cluster it runs on or None): on ``scheduler``, else a local cluster
    of ``workers`` processes (default: one per core)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    n = workers or len(os.sched_getaffinity(0))
    # the worker processes start with SIGINT ignored (Python keeps an inherited SIG_IGN): a
    # Ctrl-C reaches the whole process group, and only this client should handle it
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
        )
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def _run_points(
    sweep: Sweep,
    results: Results,
    todo: list[int],
    resumed: int,
    summary: dict,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    batch: int,
) -> None:
    """Run the points ``todo`` on Dask, each row into the journal as it arrives; a Ctrl-C cancels
    what is left (``summary["interrupted"]``)."""
    from concurrent.futures import ThreadPoolExecutor

    mcap_dir = None
    if sweep.keep_mcap != "none":
        mcap_dir = results.folder / "mcap"
        mcap_dir.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    # the base system is loaded (our FMUs built) while the worker processes start
    with ThreadPoolExecutor(1) as pool:
        loading = pool.submit(system_fmus, sweep)
        try:
            client, cluster = dask_client(scheduler, workers)
        except BaseException:
            loading.cancel()
            raise
        try:
            fmus = loading.result()
        except BaseException:
            client.close()
            if cluster is not None:
                cluster.close()
            raise
    futures = []
    try:
        shipped = client.scatter(fmus, broadcast=True)
        t1 = time.perf_counter()
        batches = [
            [
                (i, sweep.points[i], str(mcap_dir) if mcap_dir and sweep.may_keep(i) else None)
                for i in todo[k : k + batch]
            ]
            for k in range(0, len(todo), batch)
        ]
        futures = [
            client.submit(
                run_batch,
                str(sweep.run),
                b,
                sweep.peak,
                sweep.saturation_time,
                shipped,
                sweep.analysis,
                sweep.external_fmus,
                key=f"points-{sweep.digest}-{b[0][0]}-{len(b)}",
                pure=False,
            )
            for b in batches
        ]
        members = {f.key: [i for i, _, _ in b] for f, b in zip(futures, batches)}
        try:
            _collect(sweep, results, futures, members, mcap_dir, summary, progress, resumed)
        finally:
            summary["start_seconds"], summary["points_seconds"] = t1 - t0, time.perf_counter() - t1
    except KeyboardInterrupt:
        summary["interrupted"] = True
        client.cancel(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _collect(
    sweep: Sweep,
    results: Results,
    futures: list,
    members: dict,
    mcap_dir: Path | None,
    summary: dict,
    progress: bool,
    resumed: int,
) -> None:
    """Each finished task's rows into the journal (a task that broke: its points as failed)."""
    from dask.distributed import as_completed

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(sweep.points), initial=resumed, unit="point", file=sys.stderr, dynamic_ncols=True)
    try:
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as e:  # the worker process died (KilledWorker) or the task broke
                reason = f"{type(e).__name__}: {' '.join(str(e).split())}"
                rows = [
                    {"index": i, **sweep.points[i], "status": "failed", "reason": reason, "wall_time": 0.0}
                    for i in members[fut.key]
                ]
            for row in rows:
                _keep_or_drop(sweep, row, mcap_dir)
                results.append(row)
            summary["run"] += len(rows)
            if bar is not None:
                bar.update(len(rows))
    finally:
        if bar is not None:
            bar.close()


def _pictures(sweep: Sweep, results: Results, table: list[dict]) -> dict:
    """{"picture": the stability map or None, "envelope": the sensitivity envelope or None}."""
    out = {"picture": None, "envelope": None}
    axes = axes_of(sweep.names, table)
    if axes:
        boundary = gain_boundary(sweep.run, sweep.external_fmus) if GAIN in axes else None
        out["picture"] = str(
            stability_map(
                table,
                *axes,
                results.folder / "stability_map.png",
                title=f"{sweep.file.stem}: {len(table)} points",
                boundary=boundary,
            )
        )
    if any("_sigma" in r for r in table):
        out["envelope"] = str(
            envelope_picture(table, results.folder / "sensitivity_envelope.png", title=sweep.file.stem)
        )
    return out


def _keep_or_drop(sweep: Sweep, row: dict, mcap_dir: Path | None) -> None:
    if mcap_dir is None:
        return
    f = mcap_dir / f"point_{row['index']}.mcap"
    if f.exists() and not sweep.keep(row["index"], row["status"]):
        f.unlink()
    row["mcap"] = str(f) if f.exists() else ""
