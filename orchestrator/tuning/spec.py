"""A tune file (TOML): which numbers of a controller design to tune, over which uncertainty set,
for which goal under which constraints, how to search, and how to verify the result.

::

    description = "..."
    run = "../hammer.toml"          # the base run: system, machine, parameters (relative to this file)
    design = "eq34"                 # the starting design: a design of the machine's controllers
    name = "eq34_robust"            # the tuned design's name (default: <design>_tuned)
    [tunables]                      # design parameters (see components/controllers/tunable.py)
    "C1.pid.kp" = { from = 15000.0, to = 60000.0, scale = "log" }   # bounds in the design's units
    [start]                         # optional: other starting values than the design's
    "C1.pid.kp" = 20000.0
    [set]                           # the uncertainty set, in the syntax of a sweep file:
    mode = "latin"                  #   mode, n, seed, [set.parameters], [set.cross]
    n = 100
    [set.parameters]
    "actuator.force_factor_1x" = { from = 0.5, to = 1.5 }
    [goal]                          # minimized: {metric = weight}, a weighted sum
    sensitivity_peak = 1.0
    [constraints]                   # hard, at every point of the set
    gain_range = [0.5, 2.0]         # stable for every common loop-gain factor in this range
    sensitivity_peak = 4.0          # sigma_max(S) peak below this (ISO 14839-3 zone B)
    least_damping = 0.02            # damping ratio of every closed-loop pole at least this
    controller_gain = { max = 2e5, above_hz = 2000.0 }   # [A/m] sigma_max(C) above that frequency
    [search]
    generations = 40                # differential evolution: generations, population per tunable,
    population = 6                  # seed; a Nelder-Mead polish of the best (polish evaluations)
    seed = 1
    polish = 300
    continuation = [1.5]            # optional: narrower gain ranges [1/r, r] solved first
    tradeoff = [1.5, 1.25]          # optional: then the best goal for each gain range [1/r, r]
    stage_generations = 10          # generations of those stages
    [verify]                        # the co-simulation of both designs over the set (a sweep each)
    parameters = { "actuator.linear" = false, "actuator.V_max" = 150.0 }
    native = true
    peak = ["rotor.y_*"]            # as a sweep's [outputs]
    saturation_time = ["actuator.sat_*"]
    [quick]                         # --quick: a smaller set and a shorter search
    n = 4
    generations = 3

Metrics, each the worst case over the points of the set (every point with the linear loop of its
run at its own speed, the loop ``analyze`` builds): ``sensitivity_peak`` (sigma_max of the
output sensitivity S = (I + L)^-1, ISO 14839-3 zones A < 3 < B < 4 < C < 5 < D),
``least_damping`` (the smallest damping ratio of the closed-loop poles, to maximize: its goal
weight multiplies minus the ratio) and ``controller_gain`` [A/m] (the controller's largest
gain above ``[constraints.controller_gain] above_hz``, or 2 kHz; sensor noise into the amplifiers).
Every problem is one :class:`UserError` line naming the file and the key.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, ValidationError, model_validator

from ..engine.config.runfile import read_toml
from ..engine.config.schema_types import location
from ..engine.errors import UserError
from ..engine.work_limits import SWEEP_POINTS
from ..sweeps.spec import FileTable, Range, SweepDoc, Values, checked_points

METRICS = ("sensitivity_peak", "least_damping", "controller_gain")


class Tunable(FileTable):
    """A tuned number: its bounds (in the design's units) and the scale the search walks it on."""

    from_: float = Field(alias="from", allow_inf_nan=False)
    """[unit of the parameter] The lower bound."""
    to: float = Field(allow_inf_nan=False)
    """[unit of the parameter] The upper bound."""
    scale: Literal["linear", "log"] = "linear"
    """``log`` walks the range geometrically (corner frequencies, gains, damping ratios)."""

    @model_validator(mode="after")
    def _ordered(self):
        if not self.from_ < self.to:
            raise ValueError(f"from ({self.from_}) must be below to ({self.to})")
        if self.scale == "log" and self.from_ <= 0:
            raise ValueError("a log scale needs positive bounds")
        return self


class SetTable(FileTable):
    """``[set]``: the uncertainty set, in a sweep file's syntax (without run, outputs, record)."""

    mode: Literal["grid", "random", "latin"] = "grid"
    """How points are made: the Cartesian product (``grid``), uniform draws (``random``) or a Latin hypercube."""
    n: int | None = Field(default=None, ge=1)
    """The number of drawn points (``random`` and ``latin`` only)."""
    seed: int = Field(default=0, ge=0)
    """Seed of the random generator of the draws (>= 0)."""
    parameters: Annotated[dict[str, Values | Range], Field(min_length=1)]
    """Per ``instance.parameter`` (or run-file value), a list of values or a range; a comma-separated
    key ties several names to one value."""
    cross: dict[str, Values] = {}
    """``random``/``latin``: every drawn point at each combination of these values (e.g. speeds)."""


class HighGain(FileTable):
    """``[constraints.controller_gain]``: the controller's largest gain above a frequency."""

    max: float = Field(gt=0, allow_inf_nan=False)
    """[A/m] sigma_max(C(jw)) at most this."""
    above_hz: float = Field(default=2000.0, gt=0, allow_inf_nan=False)
    """[Hz] from this frequency to ten times it."""


class Constraints(FileTable):
    """``[constraints]``: hard, at every point of the set (stability at loop gain 1 always)."""

    gain_range: Annotated[list[float], Field(min_length=2, max_length=2)] | None = None
    """[low, high]: stable for every common loop-gain factor in this range (0 < low <= 1 <= high)."""
    sensitivity_peak: float | None = Field(default=None, gt=1.0)
    """sigma_max(S) peak below this (ISO 14839-3: 3 zone A, 4 zone B)."""
    least_damping: float | None = Field(default=None, ge=0.0, lt=1.0)
    """Every closed-loop pole's damping ratio at least this."""
    controller_gain: HighGain | None = None
    """The controller's high-frequency gain (sensor noise into the amplifiers)."""

    @model_validator(mode="after")
    def _range(self):
        if self.gain_range is not None and not 0 < self.gain_range[0] <= 1.0 <= self.gain_range[1]:
            raise ValueError("gain_range must be [low, high] with 0 < low <= 1 <= high")
        return self


class Search(FileTable):
    """``[search]``: differential evolution, then a Nelder-Mead polish of the best."""

    generations: int = Field(default=40, ge=1)
    """Generations of the search under the file's constraints."""
    population: int = Field(default=6, ge=2)
    """Candidates per generation, per tunable."""
    seed: int = Field(default=1, ge=0)
    """Seed of the search (the same seed replays the same candidates: a re-run resumes)."""
    polish: int = Field(default=300, ge=0)
    """Evaluations of the polish (0: none)."""
    continuation: list[Annotated[float, Field(ge=1.0)]] = []
    """Narrower gain ranges [1/r, r] solved first, the narrowest first, each stage starting from the
    best of the one before and the file's own constraints from the last: stepping stones to a wide
    range the starting design is far from."""
    tradeoff: list[Annotated[float, Field(ge=1.0)]] = []
    """Gain ranges [1/r, r] searched after the file's constraints (the widest first, each from the
    best of the one before), for the trade-off of the goal against the gain range."""
    stage_generations: int | None = Field(default=None, ge=1)
    """Generations of each continuation and trade-off stage (default: ``generations``)."""


class Verify(FileTable):
    """``[verify]``: the co-simulation sweeps of the starting and the tuned design over the set."""

    parameters: dict[str, bool | int | float | str] = {}
    """``instance.parameter`` or run-file values every point runs with (e.g. the nonlinear actuator)."""
    native: bool = True
    """Our native (C) FMUs, the tuned controller's too."""
    peak: list[str] = []
    """As a sweep's ``[outputs] peak``: max ``|x|`` of the matching outputs per point."""
    saturation_time: list[str] = []
    """As a sweep's ``[outputs] saturation_time``."""


class Quick(FileTable):
    """``[quick]``: ``tune --quick``, a check in seconds: fewer draws, a shorter search, no trade-off."""

    n: int = Field(default=4, ge=1)
    """Draws of the set (a grid: about this many of its points)."""
    generations: int = Field(default=3, ge=1)
    """Generations."""
    population: int = Field(default=4, ge=2)
    """Candidates per generation, per tunable."""
    polish: int = Field(default=0, ge=0)
    """Evaluations of the polish."""


class TuneDoc(FileTable):
    """A tune file: a design's numbers tuned over an uncertainty set for a goal under constraints."""

    description: str = ""
    """What the tuning is for (the report's title)."""
    run: Annotated[str, Field(min_length=1)]
    """The base run file, relative to the tune file: its system, machine and parameters."""
    design: Annotated[str, Field(min_length=1)]
    """The starting design: a design of the machine's controllers."""
    name: str = ""
    """The tuned design's name (default: ``<design>_tuned``)."""
    tunables: Annotated[dict[str, Tunable], Field(min_length=1)]
    """Per design parameter (``C1.pid.kp``: block, factor kind, parameter), its bounds and scale."""
    start: dict[str, float] = {}
    """Starting values of tunables other than the design's."""
    set: SetTable
    """The uncertainty set."""
    goal: Annotated[dict[str, float], Field(min_length=1)] = {"sensitivity_peak": 1.0}
    """Minimized: the weighted sum of these worst-case metrics (``sensitivity_peak``, ``least_damping``,
    ``controller_gain``)."""
    constraints: Constraints = Constraints()
    """Hard constraints at every point."""
    search: Search = Search()
    """The search."""
    verify: Verify = Verify()
    """The co-simulation of both designs over the set."""
    quick: Quick = Quick()
    """What ``--quick`` runs."""

    @model_validator(mode="after")
    def _metrics(self):
        unknown = [m for m in self.goal if m not in METRICS]
        if unknown:
            raise ValueError(f"goal: unknown metric {unknown[0]!r} (known: {', '.join(METRICS)})")
        outside = [n for n in self.start if n not in self.tunables]
        if outside:
            raise ValueError(f"start: {outside[0]!r} is not one of the tunables")
        return self


@dataclass(frozen=True)
class Tune:
    """A checked tune file: the base run, the design, the tunables, the set's points, the rest."""

    file: Path
    run: Path
    doc: TuneDoc
    points: list[dict]
    quick: bool = False

    @property
    def name(self) -> str:
        return self.doc.name or f"{self.doc.design}_tuned"

    @property
    def digest(self) -> str:
        """12 hex digits over what decides the search's evaluations: the base run file, the
        tunables, the set's points, goal, constraints and search."""
        h = hashlib.sha256(self.run.read_bytes())
        d = self.doc.model_dump(include={"design", "tunables", "start", "goal", "constraints", "search"}, by_alias=True)
        h.update(json.dumps([d, self.points, self.quick], sort_keys=True, default=str).encode())
        return h.hexdigest()[:12]


def read_tune(file: Path | str, quick: bool = False, max_points: int = SWEEP_POINTS) -> Tune:
    """Parse and check a tune file; with ``quick`` its ``[quick]`` set size and search."""
    file = Path(file)
    d = read_toml(file, "tune")
    try:
        doc = TuneDoc.model_validate(d)
        set_doc = SweepDoc.model_validate({**doc.set.model_dump(), "run": doc.run})
    except ValidationError as e:
        err = e.errors()[0]
        raise UserError(f"{file}: {location(err['loc'])}: {err['msg']}") from None
    run = (file.parent / doc.run).resolve()
    if not run.is_file():
        raise UserError(f"{file}: run = {doc.run!r}: no such file (a path relative to the tune file)")
    if quick:
        q = doc.quick
        set_doc = set_doc.model_copy(update={"n": q.n} if set_doc.mode != "grid" else {})
        doc = doc.model_copy(
            update={
                "search": doc.search.model_copy(
                    update={
                        "generations": q.generations,
                        "population": q.population,
                        "polish": q.polish,
                        "tradeoff": [],
                        "continuation": [],
                    },
                )
            }
        )
    points = checked_points(set_doc, file, max_points, where="set.parameters")
    if quick and set_doc.mode == "grid":
        points = points[:: max(1, math.ceil(len(points) / doc.quick.n))]
    return Tune(file=file, run=run, doc=doc, points=points, quick=quick)
