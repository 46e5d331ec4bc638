"""Read and check a run file (TOML): system, times, steps, start, events, logging, output.

Example (see ``models/lantto/hammer.toml``)::

    system = "system.ssd"          # .ssd or .ssp, relative to this file
    start_time = 0.0               # [s]
    stop_time = 0.3                # [s]
    step = 1e-5                    # macro step [s]
    start = "levitated"            # "rest", "settle" (see settle.py) or an application's initializer
                                   # (the AMB layer's "levitated": our FMUs at their static equilibrium)
    coupling = "gauss-seidel"      # or "jacobi" (libcosim/ecos ordering, see master.py)
    algebraic_loops = "error"      # or "iterate": fixed-point iteration at each communication point
    loop_tolerance = 1e-12         # relative change of the loop's outputs that ends the iteration
    loop_max_iterations = 100
    native = false                 # true: the application's native (compiled) builds of the FMUs its
                                   # resolver provides, where they exist (the AMB layer: run --native)
    realtime = 1.0                 # optional: pace the run to wall-clock time, x this factor (run --realtime)
    fmu_log = true                 # optional: the FMUs' debug logging on, all their log lines on /events (run --fmu-log)
    max_fmu_variables = 100000     # optional: refuse an FMU that declares more variables (before parsing it)
    [settle]                       # optional, for start = "settle" (see settle.py)
    outputs = ["rotor.y_*"]
    tolerance = 1e-8
    [steps]                        # optional: integer multiples of the macro step per instance
    controller = 1
    [swap]                         # optional: replace an instance's FMU (path relative to this file)
    controller = "my_controller.fmu"
    [parameters.actuator]          # optional: parameter/start values over the .ssd bindings
    linear = false
    [[events]]
    kind = "impulse"               # impulse | step | ramp | sine | parameter
    target = "rotor.Fd_1x"
    time = 0.01
    amplitude = 2000.0             # [unit of the target]
    duration = 1e-3
    [[inputs]]                     # optional: inputs driven from a CSV table (see input_table.py)
    file = "drive.csv"             # time, then one column per input; relative to this file
    instance = "ft"                # optional: the columns are this instance's inputs (else "instance.variable")
    [log]
    every = 1                      # log every N-th macro step
    variables = { rotor = ["y_*"] }   # glob patterns per instance; default: all outputs
    encoding = "cdr"               # or "json": the MCAP message encoding (see mcap_log.py)
    [output]
    file = "hammer.mcap"           # relative to the current folder; -o overrides
    max_gigabytes = 10.0           # refuse a run whose recording is estimated larger
    [limits]                       # optional: |value| bounds that stop the run as diverged
    "rotor.y_*" = 1e-3

The schema (types, ranges, unknown keys, times in order) is :mod:`.runfile_schema`.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from ..work_limits import FMU_VARIABLES
from .input_table import Table, read_table
from .runfile_schema import validate


@dataclass(frozen=True)
class Event:
    kind: str
    instance: str
    variable: str
    time: float
    args: dict

    def describe(self) -> str:
        a = ", ".join(f"{k}={v}" for k, v in self.args.items())
        return f"{self.kind} on {self.instance}.{self.variable} at t = {self.time:g} s ({a})"


@dataclass(frozen=True)
class TableInputs:
    """``[[inputs]]``: a read table and the instance its columns name (None: "instance.variable")."""

    table: Table
    instance: str | None = None

    def targets(self) -> dict[str, tuple[str, str]]:
        """column -> (instance, variable)."""
        out = {}
        for c in self.table.columns:
            inst, _, var = c.partition(".")
            if self.instance is not None:
                out[c] = (self.instance, c)
            elif inst and var:
                out[c] = (inst, var)
            else:
                raise UserError(
                    f"{self.table.file}: column {c!r} must be 'instance.variable' "
                    f"(or give the instance in the run file's [[inputs]])"
                )
        return out


@dataclass(frozen=True)
class SettleConfig:
    """``[settle]``: which outputs must settle, how far [their unit], over what window and limit [s]."""

    outputs: list[str] | None = None
    tolerance: float = 1e-8
    window: float = 0.05
    time_limit: float = 5.0


@dataclass
class RunConfig:
    file: Path
    system: Path
    start_time: float
    stop_time: float
    step: float
    start: str = "rest"
    coupling: str = "gauss-seidel"
    algebraic_loops: str = "error"
    loop_tolerance: float = 1e-12
    loop_max_iterations: int = 100
    steps: dict[str, int] = field(default_factory=dict)
    parameters: dict[str, dict] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    inputs: list[TableInputs] = field(default_factory=list)  # inputs driven from CSV tables
    log_every: int = 1
    log_variables: dict[str, list[str]] | None = None
    log_encoding: str = "cdr"  # MCAP message encoding of the logged channels: cdr or json
    output: Path | None = None
    max_gigabytes: float = 10.0  # estimated recording size above which the run is refused
    swap: dict[str, Path] = field(default_factory=dict)
    native: bool = False  # resolve FMUs with the application's native resolver
    realtime: float | None = None  # pace to wall-clock time x this factor (None: as fast as it goes)
    fmu_log: bool = False  # the FMUs' debug logging on, every log line on /events (run --fmu-log)
    max_fmu_variables: int = FMU_VARIABLES  # an FMU declaring more is refused before it is parsed
    settle: SettleConfig = field(default_factory=SettleConfig)
    limits: dict[str, float] = field(default_factory=dict)  # pattern -> bound on |value|


def with_parameters(cfg: RunConfig, values: dict[str, dict], **changes) -> RunConfig:
    """``cfg`` with ``values`` ({instance: {parameter: value}}) over its ``[parameters]`` and the
    fields ``changes`` (e.g. ``log_every=1``) replaced."""
    params = {**cfg.parameters}
    for inst, v in values.items():
        params[inst] = {**params.get(inst, {}), **v}
    return dataclasses.replace(cfg, parameters=params, **changes)


def read_toml(file: Path, what: str) -> dict:
    """The TOML document ``file`` (a ``what`` file: "run", "sweep"); a missing file or malformed
    TOML is one :class:`UserError` line."""
    if not file.is_file():
        raise UserError(f"{what} file not found: {file}")
    try:
        return tomllib.loads(file.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise UserError(f"{file}: malformed TOML ({e})") from None


def read_run(file: Path | str) -> RunConfig:
    """Parse and check ``file`` (see :mod:`.runfile_schema`); every problem is one
    :class:`UserError` line naming the file and the key."""
    file = Path(file)
    doc = validate(read_toml(file, "run"), str(file))
    events = []
    for e in doc.events:
        inst, var = e.target.split(".", 1)
        args = e.model_dump(by_alias=True, exclude={"kind", "target", "time"}, exclude_none=True)
        events.append(Event(e.kind, inst, var, e.time, args))
    return RunConfig(
        file=file,
        system=(file.parent / doc.system).resolve(),
        start_time=doc.start_time,
        stop_time=doc.stop_time,
        step=doc.step,
        start=doc.start,
        coupling=doc.coupling,
        algebraic_loops=doc.algebraic_loops,
        loop_tolerance=doc.loop_tolerance,
        loop_max_iterations=doc.loop_max_iterations,
        steps=dict(doc.steps),
        parameters={k: dict(v) for k, v in doc.parameters.items()},
        events=events,
        inputs=[TableInputs(read_table(file.parent / i.file), i.instance) for i in doc.inputs],
        log_every=doc.log.every,
        log_variables=doc.log.variables,
        log_encoding=doc.log.encoding,
        output=Path(doc.output.file) if doc.output.file else None,
        max_gigabytes=doc.output.max_gigabytes,
        swap={k: (file.parent / f).resolve() for k, f in doc.swap.items()},
        native=doc.native,
        realtime=doc.realtime,
        fmu_log=doc.fmu_log,
        max_fmu_variables=doc.max_fmu_variables,
        settle=SettleConfig(doc.settle.outputs, doc.settle.tolerance, doc.settle.window, doc.settle.time_limit),
        limits=dict(doc.limits),
    )
