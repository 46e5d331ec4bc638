"""A sweep file (TOML): the base run, how the points are drawn, what each point reports.

::

    run = "hammer.toml"                  # the base run file, relative to this file
    mode = "grid"                        # grid | random | latin (random and latin: n and seed)
    native = false                       # true: our native (C) FMUs where they exist
    n = 200
    seed = 1
    [parameters]                         # FMU parameters (instance.parameter) or run-file values
    "controller.gain" = [0.3, 0.45, 1.0, 2.5, 3.4]          # values
    "actuator.V_max" = { from = 75.0, to = 150.0, n = 4 }   # grid: n values from..to; else uniform
    "stop_time" = [0.05]
    "rotor.sensor_gain_1x, rotor.sensor_gain_1y" = { from = 0.9, to = 1.1 }   # one value for both
    [cross]                              # random/latin: every drawn point at each combination
    "rotor.Omega" = [0.0, 3392.92]       # of these values (a grid, the last varying fastest)
    [outputs]
    peak = ["rotor.y_*"]                 # max |x| over the logged points of each matching output
    saturation_time = ["actuator.sat_*"] # logged time with the flag >= 0.5 [s]
    analysis = true                      # the linear analysis at this point (see analysis.py)
    [record]
    keep_mcap = "failed"                 # none | failed | all | a list of point indices

Grid points are the Cartesian product in the order the parameters are listed (the last varies
fastest); random points draw each parameter uniformly (a range) or uniformly among its values
(a list) with numpy's generator of ``seed``; latin points are a Latin hypercube (scipy's
``qmc.LatinHypercube`` of ``seed``) over the ranges, values lists taken by equal-width strata.
A key naming several parameters (comma-separated) is one dimension: every name takes the same
value (the x and y sensors of one end share their sensitivity, Lantto Sec 3.3); each name is a
column of the results. ``[cross]`` (random and latin only) runs every drawn point at each
combination of its values, so draws can be compared between, e.g., speeds: the points are
draw-major, and the row's ``draw`` is the index of its draw.
Every problem is one :class:`UserError` line naming the file and the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..engine.config.runfile import read_toml
from ..engine.config.schema_types import location
from ..engine.errors import UserError
from ..engine.work_limits import SWEEP_POINTS

#: the point key of a [cross] sweep's draw index (not a parameter)
DRAW = "draw"
#: run-file values a sweep may set by name (the rest are instance.parameter)
RUN_KEYS = {"stop_time": float, "step": float, "start_time": float, "start": str, "coupling": str}


class FileTable(BaseModel):
    """A table of a sweep or tune file: strict types, no unknown keys, attribute docstrings."""

    model_config = ConfigDict(
        strict=True, extra="forbid", frozen=True, populate_by_name=True, use_attribute_docstrings=True
    )


class Range(FileTable):
    """A parameter's range: ``n`` values from ``from`` to ``to`` in a grid, else drawn uniformly."""

    from_: float = Field(alias="from", allow_inf_nan=False)
    """[unit of the parameter] The lower end."""
    to: float = Field(allow_inf_nan=False)
    """[unit of the parameter] The upper end."""
    n: int | None = Field(default=None, ge=1)
    """The number of grid values, ends included (grid mode only)."""


Values = Annotated[list[bool | int | float | str], Field(min_length=1)]


class Outputs(FileTable):
    """``[outputs]``: the figures each point's row reports."""

    peak: list[str] = []
    """``instance.variable`` glob patterns: max ``|x|`` over the logged points of each matching output."""
    saturation_time: list[str] = []
    """``instance.variable`` glob patterns of flags: logged time [s] with the flag >= 0.5."""
    analysis: bool = False
    """The point's linear analysis at its own speed: stability, gain range, sensitivity peak and zone."""


class Record(FileTable):
    """``[record]``: which points keep their MCAP recording."""

    keep_mcap: Literal["none", "failed", "all"] | list[Annotated[int, Field(ge=0)]] = "none"
    """``none``, ``failed`` (points not ``ok``), ``all``, or a list of point indices."""


class SweepDoc(FileTable):
    """A sweep file: a base run over a set of points, one row per point."""

    run: Annotated[str, Field(min_length=1)]
    """The base run file, relative to the sweep file."""
    mode: Literal["grid", "random", "latin"] = "grid"
    """How points are made: the Cartesian product (``grid``), uniform draws (``random``) or a Latin hypercube."""
    native: bool = False
    """Our native (C) FMUs where they exist."""
    n: int | None = Field(default=None, ge=1)
    """The number of drawn points (``random`` and ``latin`` only)."""
    seed: int = Field(default=0, ge=0)
    """Seed of the random generator of the draws (>= 0)."""
    parameters: Annotated[dict[str, Values | Range], Field(min_length=1)]
    """Per ``instance.parameter`` or run-file value (``stop_time``, ``step``, ``start_time``, ``start``,
    ``coupling``), a list of values or a range; a comma-separated key ties several names to one value."""
    cross: dict[str, Values] = {}
    """``random``/``latin``: every drawn point is run at each combination of these values."""
    outputs: Outputs = Outputs()
    """The figures of each row."""
    record: Record = Record()
    """Which points keep their recording."""

    @model_validator(mode="after")
    def _consistent(self):
        seen = set()
        for key in [*self.parameters, *self.cross]:
            for name in names_of(key):
                if name not in RUN_KEYS and "." not in name:
                    raise ValueError(
                        f"parameters: {name!r} is neither instance.parameter nor a run-file value "
                        f"({', '.join(RUN_KEYS)})"
                    )
                if name in seen:
                    raise ValueError(f"parameters: {name!r} is given twice")
                seen.add(name)
        if self.cross and self.mode == "grid":
            raise ValueError("cross is for mode = 'random' or 'latin' (in a grid, list the values under parameters)")
        if self.mode == "grid":
            for name, p in self.parameters.items():
                if isinstance(p, Range) and p.n is None:
                    raise ValueError(f"parameters.{name}: a grid range needs n")
            if self.n is not None:
                raise ValueError("n is for mode = 'random' or 'latin' (a grid has as many points as its product)")
        elif self.n is None:
            raise ValueError(f"mode = {self.mode!r} needs n (the number of points)")
        return self


@dataclass(frozen=True)
class Sweep:
    """A checked sweep file: the base run file, the points (index -> {name: value}), the outputs."""

    file: Path
    run: Path
    names: list[str]
    points: list[dict]
    peak: list[str]
    saturation_time: list[str]
    keep_mcap: str | frozenset
    native: bool = False
    analysis: bool = False
    external_fmus: bool = False  # the caller's choice, never the file's: .ssd sources outside its folder

    @property
    def digest(self) -> str:
        """12 hex digits over what decides the results: the base run file and the points."""
        h = hashlib.sha256(self.run.read_bytes())
        h.update(
            json.dumps(
                [self.points, self.peak, self.saturation_time, self.native, self.analysis], sort_keys=True
            ).encode()
        )
        return h.hexdigest()[:12]

    def may_keep(self, index: int) -> bool:
        """Whether point ``index`` records an MCAP at all (kept or not after its status is known)."""
        return self.keep_mcap in ("all", "failed") or (
            isinstance(self.keep_mcap, frozenset) and index in self.keep_mcap
        )

    def keep(self, index: int, status: str) -> bool:
        """Whether point ``index``'s MCAP is kept."""
        if isinstance(self.keep_mcap, frozenset):
            return index in self.keep_mcap
        return self.keep_mcap == "all" or (self.keep_mcap == "failed" and status != "ok")


def names_of(key: str) -> list[str]:
    """The parameter names of a ``[parameters]`` key (several, comma-separated, share one value)."""
    return [n.strip() for n in key.split(",") if n.strip()]


def _expand(key_values: dict) -> dict:
    """{name: value} of {key: value}, a key's value given to each of its names."""
    return {n: v for k, v in key_values.items() for n in names_of(k)}


def _product(table: dict) -> list[dict]:
    """The Cartesian product of {key: values or Range}, the last key varying fastest."""
    axes = [list(np.linspace(p.from_, p.to, p.n)) if isinstance(p, Range) else list(p) for p in table.values()]
    return [_expand({k: _plain(v) for k, v in zip(table, combo)}) for combo in itertools.product(*axes)]


def points_of(doc: SweepDoc) -> list[dict]:
    """The points of a checked sweep document, in the order of its rows."""
    return _product(doc.parameters) if doc.mode == "grid" else _sampled(doc)


def _sampled(doc: SweepDoc) -> list[dict]:
    """random: independent uniform draws; latin: a Latin hypercube, one stratum per point."""
    names = list(doc.parameters)
    if doc.mode == "random":
        u = np.random.default_rng(doc.seed).random((doc.n, len(names)))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(names), seed=doc.seed).random(doc.n)
    points = []
    for row in u:
        pt = {}
        for name, x in zip(names, row):
            p = doc.parameters[name]
            pt[name] = (
                _plain(p.from_ + (p.to - p.from_) * x)
                if isinstance(p, Range)
                else _plain(p[min(int(x * len(p)), len(p) - 1)])
            )
        points.append(_expand(pt))
    if doc.cross:
        combos = _product(doc.cross)
        points = [{DRAW: d, **pt, **c} for d, pt in enumerate(points) for c in combos]
    return points


def _plain(v):
    """A JSON/TOML-friendly Python scalar (numpy floats become floats)."""
    return float(v) if isinstance(v, (float, np.floating)) else v


def point_count(doc: SweepDoc) -> int:
    """The number of points ``doc`` makes, counted before any is made."""
    if doc.mode == "grid":
        return math.prod(p.n if isinstance(p, Range) and p.n is not None else len(p) for p in doc.parameters.values())
    return (doc.n or 0) * math.prod(len(v) for v in doc.cross.values())


def checked_points(doc: SweepDoc, file: Path, max_points: int, where: str = "parameters") -> list[dict]:
    """The points of ``doc`` (of ``file``; its parameters under the table ``where``) after the checks
    the schema cannot make: run-file values that must be numbers, at most ``max_points`` points."""
    for key, p in [*doc.parameters.items(), *doc.cross.items()]:
        vals = [p.from_, p.to] if isinstance(p, Range) else p
        for name in names_of(key):
            if RUN_KEYS.get(name) is float and not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in vals
            ):
                raise UserError(f"{file}: {where}.{name}: must be numbers")
    count = point_count(doc)
    if count > max_points:
        raise UserError(f"{file}: {count:,} points asked for, more than {max_points:,} (--max-points N allows more)")
    return points_of(doc)


def read_sweep(file: Path | str, max_points: int = SWEEP_POINTS) -> Sweep:
    """Parse and check a sweep file; its points drawn (at most ``max_points`` of them)."""
    file = Path(file)
    d = read_toml(file, "sweep")
    try:
        doc = SweepDoc.model_validate(d)
    except ValidationError as e:
        err = e.errors()[0]
        where = location(err["loc"])
        raise UserError(f"{file}: {where}: {err['msg']}") from None
    run = (file.parent / doc.run).resolve()
    if not run.is_file():
        raise UserError(f"{file}: run = {doc.run!r}: no such file (a path relative to the sweep file)")
    points = checked_points(doc, file, max_points)
    keep = doc.record.keep_mcap
    names = [n for k in [*doc.parameters, *doc.cross] for n in names_of(k)]
    return Sweep(
        file=file,
        run=run,
        names=names,
        points=points,
        peak=list(doc.outputs.peak),
        saturation_time=list(doc.outputs.saturation_time),
        keep_mcap=frozenset(keep) if isinstance(keep, list) else keep,
        native=doc.native,
        analysis=doc.outputs.analysis,
    )
