"""The search: scipy's differential evolution over the unit cube of the tunables, then a
Nelder-Mead polish of the best candidate; every evaluation journaled, the evaluations of a
generation spread over Dask.

Differential evolution (Storn & Price 1997) because the worst case over a set is not smooth (the
worst point and the peak's mode change between candidates) and the constraints are
yes-or-no at their edges: a population search needs neither gradients nor a feasible start, and
its generations are independent evaluations to spread over workers. The polish (Nelder-Mead,
bounded, with the dimension-adapted parameters of Gao and Han 2012) takes the best candidate
into the corner of its basin the population only samples; on the Lantto tuning it is where most
of the improvement is made once the population has found a feasible design.

Resuming: the search is deterministic for its seed, so a run replays the candidates of an
interrupted one; every evaluation is appended to the journal as it arrives, and a candidate
already in it is not evaluated again.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..sweeps.table import cut_torn_line
from .objective import Problem
from .spec import Search


def evaluate_many(problem: Problem, xs: list[list[float]]) -> list[dict]:
    """The figures of several candidates (one Dask task)."""
    return [problem.evaluate(np.asarray(x)) for x in xs]


def _key(stage: str, x) -> tuple:
    return (stage, *np.round(np.asarray(x, float), 12).tolist())


class Journal:
    """The evaluations of a tuning folder (``candidates.jsonl``, one JSON row per candidate)."""

    def __init__(self, file: Path):
        self.file = file
        self.rows: list[dict] = []
        self._seen: dict[tuple, dict] = {}
        cut_torn_line(file)  # the line a killed tuning was writing
        if file.is_file():
            for line in file.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:  # a line torn by an interruption
                    continue
                self._remember(row)

    def _remember(self, row: dict) -> None:
        self.rows.append(row)
        self._seen[_key(row["stage"], row["x"])] = row

    def get(self, stage: str, x) -> dict | None:
        return self._seen.get(_key(stage, x))

    def add(self, rows: list[dict]) -> None:
        with open(self.file, "a") as f:
            for row in rows:
                f.write(json.dumps(row, default=_plain) + "\n")
                self._remember(row)

    def best(self, stage: str) -> dict:
        """The stage's best row (the smallest search value)."""
        return min((r for r in self.rows if r["stage"] == stage), key=lambda r: r["value"])


def _plain(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(type(v))


class Evaluator:
    """Evaluates candidates of one stage: from the journal where it has them, the rest locally
    or on Dask (``client``), in ``chunks`` tasks per generation."""

    def __init__(self, problem: Problem, journal: Journal, stage: str, client=None, chunks: int = 1):
        self.problem, self.journal, self.stage = problem, journal, stage
        self.client, self.chunks = client, max(1, chunks)
        self.generation = 0
        self.evaluated = 0
        self.replayed = 0
        self.seconds = 0.0
        self._remote = client.scatter(problem, broadcast=True) if client is not None else None

    def rows(self, xs: list[np.ndarray]) -> list[dict]:
        """The journal rows of candidates ``xs`` (evaluated where the journal lacks them)."""
        found = [self.journal.get(self.stage, x) for x in xs]
        todo = [k for k, r in enumerate(found) if r is None]
        self.replayed += len(xs) - len(todo)
        if todo:
            t0 = time.perf_counter()
            batch = [np.asarray(xs[k], float).tolist() for k in todo]
            figures = self._evaluate(batch)
            self.seconds += time.perf_counter() - t0
            self.evaluated += len(todo)
            new = []
            for k, x, fig in zip(todo, batch, figures):
                row = {
                    "stage": self.stage,
                    "index": len(self.journal.rows) + len(new),
                    "generation": self.generation,
                    "x": x,
                    **self.problem.values(np.asarray(x)),
                    **fig,
                }
                new.append(row)
                found[k] = row
            self.journal.add(new)
        return [r for r in found if r is not None]

    def _evaluate(self, batch: list[list[float]]) -> list[dict]:
        if self.client is None or len(batch) == 1:
            return evaluate_many(self.problem, batch)
        parts = [p.tolist() for p in np.array_split(np.arange(len(batch)), min(self.chunks, len(batch))) if p.size]
        futures = self.client.map(
            evaluate_many, [self._remote] * len(parts), [[batch[i] for i in p] for p in parts], pure=False
        )
        out: list[dict] = []
        for f in futures:
            out.extend(f.result())
        return out

    def map(self, _func, population) -> list[float]:
        """scipy's map-like ``workers``: the values of a generation's candidates."""
        values = [r["value"] for r in self.rows([np.asarray(x) for x in population])]
        self.generation += 1
        return values

    def value(self, x: np.ndarray) -> float:
        return self.rows([np.asarray(x)])[0]["value"]


def differential_evolution(
    problem: Problem,
    search: Search,
    evaluator: Evaluator,
    x0: np.ndarray,
    report: Callable[[str], None] = lambda s: print(s, file=sys.stderr),
) -> dict:
    """The best journal row of a stage: differential evolution from a population holding ``x0``
    (the starting design), then the polish."""
    from scipy.optimize import differential_evolution as de
    from scipy.optimize import minimize

    n = len(problem.names)
    evaluator.rows([x0])

    def callback(intermediate_result) -> None:
        best = evaluator.journal.best(evaluator.stage)
        report(
            f"{evaluator.stage}: generation {evaluator.generation - 1}/{search.generations}, {_progress(evaluator, best)}"
        )

    found = de(
        evaluator.value,
        [(0.0, 1.0)] * n,
        x0=x0,
        popsize=search.population,
        maxiter=search.generations,
        seed=search.seed,
        tol=0.0,
        polish=False,
        init="latinhypercube",
        updating="deferred",
        workers=evaluator.map,
        callback=callback,
    )
    if search.polish:
        minimize(
            evaluator.value,
            found.x,  # (not the journal's best: a resumed stage holds its polish's rows already)
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * n,
            # adaptive: the simplex parameters scaled with the dimension (Gao and Han 2012)
            options={"maxfev": search.polish, "xatol": 1e-4, "fatol": 1e-4, "adaptive": True},
        )
        report(f"{evaluator.stage}: polished, {_progress(evaluator, evaluator.journal.best(evaluator.stage))}")
    return evaluator.journal.best(evaluator.stage)


def _progress(ev: Evaluator, best: dict) -> str:
    per = ev.seconds / ev.evaluated if ev.evaluated else 0.0
    what = (
        f"best worst-case sigma(S) {best['sensitivity_peak']:.3f}, goal {best['goal']:.4g}"
        if best["feasible"]
        else f"no feasible candidate yet (violation {best['violation']:.3g})"
    )
    return f"{ev.evaluated + ev.replayed} evaluations ({ev.replayed} from the journal, {per:.2f} s each): {what}"
