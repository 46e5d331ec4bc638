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
    [log]
    every = 1                      # log every N-th macro step
    variables = { rotor = ["y_*"] }   # glob patterns per instance; default: all outputs
    [output]
    file = "hammer.mcap"           # relative to the current folder; -o overrides
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .errors import UserError

EVENT_FIELDS = {
    "impulse": {"amplitude", "duration"},
    "step": {"value"},
    "ramp": {"value", "duration"},
    "sine": {"amplitude", "frequency"},
    "parameter": {"value"},
}
EVENT_OPTIONAL = {"sine": {"phase_deg", "until"}, "ramp": {"from"}}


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
    log_every: int = 1
    log_variables: dict[str, list[str]] | None = None
    output: Path | None = None
    swap: dict[str, Path] = field(default_factory=dict)
    settle: SettleConfig = field(default_factory=SettleConfig)
    limits: dict[str, float] = field(default_factory=dict)      # pattern -> bound on |value|


def _num(d: dict, key: str, where: str, default=None, finite: bool = True) -> float:
    if key not in d:
        if default is None:
            raise UserError(f"{where}: missing '{key}'")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise UserError(f"{where}: '{key}' must be a number, got {v!r}")
    if finite and not math.isfinite(v):
        raise UserError(f"{where}: '{key}' must be a finite number, got {v!r}")
    return float(v)


def _settle(d: dict, where: str) -> SettleConfig:
    if not isinstance(d, dict):
        raise UserError(f"{where} must be a table")
    unknown = set(d) - {"outputs", "tolerance", "window", "time_limit"}
    if unknown:
        raise UserError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (known: outputs, tolerance, window, time_limit)")
    outs = d.get("outputs")
    if outs is not None and (not isinstance(outs, list) or not all(isinstance(o, str) and "." in o for o in outs)):
        raise UserError(f"{where}: outputs must be a list of 'instance.variable' patterns, got {outs!r}")
    s = SettleConfig(outs, _num(d, "tolerance", where, 1e-8), _num(d, "window", where, 0.05),
                     _num(d, "time_limit", where, 5.0))
    if s.tolerance <= 0 or s.window <= 0 or s.time_limit < s.window:
        raise UserError(f"{where}: tolerance and window must be positive and time_limit at least one window")
    return s


def read_run(file: Path | str) -> RunConfig:
    """Parse and check ``file``; every problem is a :class:`UserError` naming the file."""
    file = Path(file)
    if not file.is_file():
        raise UserError(f"run file not found: {file}")
    text = file.read_text()
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise UserError(f"{file}: malformed TOML ({e})") from None
    where = str(file)
    known = {"system", "start_time", "stop_time", "step", "start", "steps", "parameters", "events", "log", "output",
             "description", "swap", "settle", "limits", "coupling", "algebraic_loops", "loop_tolerance", "loop_max_iterations"}
    unknown = set(d) - known
    if unknown:
        raise UserError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(known))})")
    if "system" not in d:
        raise UserError(f"{where}: missing 'system' (the .ssd file)")
    cfg = RunConfig(file=file, system=(file.parent / d["system"]).resolve(),
                    start_time=_num(d, "start_time", where, 0.0), stop_time=_num(d, "stop_time", where),
                    step=_num(d, "step", where))
    if cfg.step <= 0:
        raise UserError(f"{where}: step must be positive, got {cfg.step}")
    if cfg.stop_time <= cfg.start_time:
        raise UserError(f"{where}: stop_time {cfg.stop_time} must be after start_time {cfg.start_time}")
    cfg.start = d.get("start", "rest")
    if not isinstance(cfg.start, str) or not cfg.start.isidentifier():
        raise UserError(f"{where}: start must be a name such as 'rest', 'settle' or 'levitated', got {cfg.start!r}")
    cfg.settle = _settle(d.get("settle", {}), f"{where}: settle")
    lim = d.get("limits", {})
    if not isinstance(lim, dict):
        raise UserError(f"{where}: limits must be a table of 'instance.variable' = bound")
    for pat, bound in lim.items():
        if "." not in pat:
            raise UserError(f"{where}: limits: {pat!r} must be 'instance.variable' (glob patterns allowed)")
        b = _num(lim, pat, f"{where}: limits", finite=False)
        if not b > 0:
            raise UserError(f"{where}: limits.{pat} must be positive (inf switches a default off), got {b}")
        cfg.limits[pat] = b
    cfg.coupling = d.get("coupling", "gauss-seidel")
    if cfg.coupling not in ("gauss-seidel", "jacobi"):
        raise UserError(f"{where}: coupling must be 'gauss-seidel' or 'jacobi', got {cfg.coupling!r}")
    cfg.algebraic_loops = d.get("algebraic_loops", "error")
    if cfg.algebraic_loops not in ("error", "iterate"):
        raise UserError(f"{where}: algebraic_loops must be 'error' or 'iterate', got {cfg.algebraic_loops!r}")
    cfg.loop_tolerance = _num(d, "loop_tolerance", where, 1e-12)
    n_it = d.get("loop_max_iterations", 100)
    if not isinstance(n_it, int) or isinstance(n_it, bool) or n_it < 1 or cfg.loop_tolerance <= 0:
        raise UserError(f"{where}: loop_max_iterations must be a positive integer and loop_tolerance positive")
    cfg.loop_max_iterations = n_it
    for inst, n in d.get("steps", {}).items():
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise UserError(f"{where}: steps.{inst} must be a positive integer multiple of the macro step, got {n!r}")
        cfg.steps[inst] = n
    cfg.parameters = {k: dict(v) for k, v in d.get("parameters", {}).items()}
    for inst, f in d.get("swap", {}).items():
        if not isinstance(f, str):
            raise UserError(f"{where}: swap.{inst} must be the path of an FMU, got {f!r}")
        cfg.swap[inst] = (file.parent / f).resolve()
    for i, e in enumerate(d.get("events", [])):
        w = f"{where}: events[{i}]"
        kind = e.get("kind")
        if kind not in EVENT_FIELDS:
            raise UserError(f"{w}: unknown event kind {kind!r} (known: {', '.join(EVENT_FIELDS)})")
        target = e.get("target", "")
        if "." not in target:
            raise UserError(f"{w}: target must be 'instance.variable', got {target!r}")
        inst, var = target.split(".", 1)
        allowed = EVENT_FIELDS[kind] | EVENT_OPTIONAL.get(kind, set()) | {"kind", "target", "time"}
        extra = set(e) - allowed
        if extra:
            raise UserError(f"{w}: unknown field(s) {', '.join(sorted(extra))} for a {kind} event")
        args = {k: _num(e, k, w) for k in EVENT_FIELDS[kind]}
        for k in EVENT_OPTIONAL.get(kind, ()):
            if k in e:
                args[k] = _num(e, k, w)
        if kind in ("impulse", "ramp") and args["duration"] <= 0:
            raise UserError(f"{w}: duration must be positive")
        cfg.events.append(Event(kind, inst, var, _num(e, "time", w), args))
    log = d.get("log", {})
    cfg.log_every = int(log.get("every", 1))
    if cfg.log_every < 1:
        raise UserError(f"{where}: log.every must be >= 1")
    if "variables" in log:
        cfg.log_variables = {k: list(v) for k, v in log["variables"].items()}
    out = d.get("output", {}).get("file")
    cfg.output = Path(out) if out else None
    return cfg
