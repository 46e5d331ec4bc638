"""Fixed-step co-simulation master with per-instance integer step multiples.

:class:`Simulation` configures a run of a loaded system: it checks the run file against the
system, sets up the output buffers and the log channels, initializes the FMUs and builds the step
plan (:mod:`.plan_builder`); :meth:`Simulation.run` then steps it with :class:`~.stepping.Stepping`
(what one communication point does is described there, once) and maps how the run ended to its
status.

Initialization (:meth:`Simulation.initialize`): set up every FMU, apply the ``.ssd`` bindings and
the run file's ``[parameters]``, run the start initializer in initialization mode (``rest``: none;
others, such as the AMB layer's ``levitated``, are given by the application), exit
initialization; ``start = "settle"`` then steps the loop with events held off until the chosen
outputs settle (:mod:`.settle`), and the run's clock starts at ``start_time`` from there.
"""

from __future__ import annotations

import ctypes
import fnmatch
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from typing import TextIO

from ..config.input_table import TableInput
from ..config.recording_size import check_recording_size
from ..config.runfile import RunConfig
from ..errors import Diverged, OutputFailure, Stopped, Terminated, UserError, step_of
from ..load.fmu import FmuInstance, RealBatch, accepts
from ..load.system import System
from ..observe.observer import Channel, Observer, RunInfo, RunResult
from .algorithms import algorithm_for
from .events import ScheduledEvents
from .fastpath import FastPath
from .limits import Limits, bound_of
from .pacing import Pacer
from .plan import StepPlan
from .plan_builder import build_plan
from .row_layout import RowLayout
from .settle import settle
from .stepping import Stepping

#: a start initializer: called in initialization mode, returns {instance: {variable: value}} to set
Initializer = Callable[[Mapping[str, FmuInstance]], dict[str, dict[str, object]]]
#: default limits of an application: called after initialization, returns {pattern: bound or
#: (bound, what crossing it means)}
DefaultLimits = Callable[[Mapping[str, FmuInstance]], dict[str, float]]
#: an application's checks of the initialized system: warnings (one line each) for the run's events
Checks = Callable[[Mapping[str, FmuInstance]], list[str]]

BUILT_IN_STARTS = ("rest", "settle")
#: FMI status codes (2.0 and 3.0 share 0-4) of a log line and the event level they are reported at
FMI_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}
FMI_LEVEL = {0: "INFO", 1: "WARNING", 2: "WARNING", 3: "ERROR", 4: "FATAL", 5: "INFO"}


class Simulation:
    """A configured run of a loaded system."""

    def __init__(
        self,
        system: System,
        cfg: RunConfig,
        initializers: Mapping[str, Initializer] | None = None,
        default_limits: DefaultLimits | None = None,
        checks: Checks | None = None,
    ):
        self.system = system
        self.default_limits = default_limits
        self.checks = checks
        #: set (to a signal name) by a signal handler: the run stops at the next communication point
        self.stop_requested: list[str] = []
        self.cfg = cfg
        self.h = cfg.step
        self.t0 = cfg.start_time
        self.initializers = dict(initializers or {})
        self.warnings: list[str] = list(system.warnings)
        self.nsteps = int(round((cfg.stop_time - cfg.start_time) / cfg.step))  # whole: checked by the schema
        self._check_names()
        self.parameters = self._run_parameters()
        self.mult = {n: cfg.steps.get(n, 1) for n in system.instances}
        self._check_events()
        self.tables = self._table_inputs()
        self.channels = self._log_spec()
        self._build_outputs()
        check_recording_size(cfg, self.nsteps, self.log_channels)
        self.start_values: dict[str, dict[str, object]] = {}
        self.settle_time = 0.0  # [s] FMU time spent settling before the run's clock started
        self._plan: StepPlan | None = None
        #: run blocks of points in the compiled loop (:mod:`.fastpath`) where the system allows it
        self.fast_path = True
        #: a text stream that also gets the run's own warnings as they arise (the CLI's stderr), or None
        self.warn_stream: TextIO | None = None
        #: the communication point being stepped (the compiled loop writes it too): the time of an FMU's log line
        self._point = ctypes.c_long(0)
        #: FMU log lines not reported yet: (t, instance, FMI status, category, message)
        self._fmu_lines: list[tuple[float, str, int, str, str]] = []
        self.fmu_lines = 0  # FMU log lines reported in the last run
        self._hook_fmu_logs()
        #: which loop stepped the last run: "compiled" or "python (<why>)", and the points it compiled
        self.loop = "python"
        self.compiled_points = 0

    # ---- set-up -----------------------------------------------------------------------
    def _check_names(self) -> None:
        """Refuse a start, or an instance of [steps] or [parameters], the system does not know."""
        cfg, inst = self.cfg, self.system.instances
        if cfg.start not in BUILT_IN_STARTS and cfg.start not in self.initializers:
            known = ", ".join([*BUILT_IN_STARTS, *self.initializers])
            raise UserError(f"{cfg.file}: start = {cfg.start!r} is not known here (known: {known})")
        for name in list(cfg.steps) + list(cfg.parameters):
            if name not in inst:
                raise UserError(f"{cfg.file}: no instance named {name!r} (instances: {', '.join(inst)})")

    def _check_events(self) -> None:
        """Refuse an event on an unknown instance, or on a variable it cannot change."""
        inst = self.system.instances
        for e in self.cfg.events:
            if e.instance not in inst:
                raise UserError(
                    f"event {e.describe()}: no instance named {e.instance!r} (instances: {', '.join(inst)})"
                )
            v = inst[e.instance].var(e.variable)
            if e.kind == "parameter":
                if v.causality != "parameter" or v.variability != "tunable":
                    raise UserError(f"event {e.describe()}: {e.instance}.{e.variable} is not a tunable parameter")
            elif v.causality != "input" or v.kind != "real":
                raise UserError(f"event {e.describe()}: {e.instance}.{e.variable} is not a Real/Float input")

    def _hook_fmu_logs(self) -> None:
        """Every instance's log lines so far kept (stamped at the start time), later ones stamped
        by :meth:`_fmu_logger`; debug logging on where the run file asks for it."""
        for n, fmu in self.system.instances.items():
            if self.cfg.fmu_log:
                fmu.debug_logging()
            self._fmu_lines += [(self.t0, n, *line) for line in fmu.log_lines]
            fmu.log_lines.clear()
            fmu.on_log = self._fmu_logger(n)

    def _fmu_logger(self, name: str) -> Callable[[int, str, str], None]:
        """The log sink of instance ``name``: its lines are stamped with the point being stepped
        (before the run: the start time) and reported at the next communication point."""

        def log(status: int, category: str, message: str) -> None:
            self._fmu_lines.append((self.t0 + self._point.value * self.h, name, status, category, message))

        return log

    def _report_fmu_lines(self) -> None:
        """The FMU log lines so far onto the event channel, with their instance, category and status."""
        lines, self._fmu_lines = self._fmu_lines, []
        self.fmu_lines += len(lines)
        for t, name, status, category, message in lines:
            self.emit(
                t,
                FMI_LEVEL.get(status, "INFO"),
                message,
                {"name": name, "category": category, "status": FMI_STATUS.get(status, str(status))},
            )

    def _run_parameters(self) -> dict[str, dict]:
        """The run file's [parameters]; those a swapped-in FMU lacks are dropped (or refused)."""
        out: dict[str, dict] = {}
        dropped: list[str] = []
        for n, values in self.cfg.parameters.items():
            fmu = self.system.instances[n]
            out[n] = {}
            for p, v in values.items():
                if p not in fmu.variables and n in self.system.swapped and not self.system.strict:
                    dropped.append(f"{n}.{p}")
                    continue
                var = fmu.var(p)
                if var.causality not in ("parameter", "input"):
                    raise UserError(f"parameters.{n}.{p}: {p} is an {var.causality}, not a parameter or input")
                if not accepts(var.kind, v):
                    raise UserError(f"parameters.{n}.{p}: {p} is a {var.type}, got {v!r}")
                out[n][p] = v
        if dropped:
            self.warnings.append(f"run-file parameters the swapped-in FMU does not have, dropped: {', '.join(dropped)}")
        return out

    def _table_inputs(self) -> dict[tuple[str, str], TableInput]:
        """(instance, input) -> its column of a ``[[inputs]]`` table; an input a table drives is
        an unconnected input of a supported type that no event manipulates."""
        inst = self.system.instances
        connected = {(l.dst, l.dst_var): l for l in self.system.links}
        by_events = {(e.instance, e.variable) for e in self.cfg.events}
        out: dict[tuple[str, str], TableInput] = {}
        for spec in self.cfg.inputs:
            f = spec.table.file
            for col, (n, v) in spec.targets().items():
                if n not in inst:
                    raise UserError(f"{f}: column {col!r}: no instance named {n!r} (instances: {', '.join(inst)})")
                var = inst[n].var(v)
                if var.causality != "input" or var.kind not in ("real", "integer", "boolean"):
                    raise UserError(
                        f"{f}: column {col!r}: {n}.{v} is a {var.type} {var.causality}, "
                        f"not a Real, Integer or Boolean input"
                    )
                if (n, v) in connected:
                    l = connected[(n, v)]
                    raise UserError(
                        f"{f}: column {col!r}: {n}.{v} is connected from {l.src}.{l.src_var}; "
                        f"a table drives unconnected inputs only"
                    )
                if (n, v) in by_events or (n, v) in out:
                    raise UserError(
                        f"{f}: column {col!r}: {n}.{v} is driven twice "
                        f"({'by events' if (n, v) in by_events else 'by two tables'})"
                    )
                held = not (var.kind == "real" and var.variability == "continuous")
                out[(n, v)] = TableInput(spec.table.times, spec.table.columns[col], held)
        return out

    def _log_spec(self) -> dict[str, list[str]]:
        inst = self.system.instances
        spec = self.cfg.log_variables
        out = {}
        for name in spec or {}:
            if name not in inst:
                raise UserError(f"log.variables: no instance named {name!r} (instances: {', '.join(inst)})")
        for name, fmu in inst.items():
            outputs = [n for n in fmu.names("output") if fmu.var(n).kind in ("real", "integer", "boolean")]
            numeric = set(outputs)
            skipped = [f"{n} ({fmu.var(n).type})" for n in fmu.names("output") if n not in numeric]
            if skipped and (spec is None or name in spec):
                self.warnings.append(
                    f"{name}: outputs not recorded (only numbers and Booleans are): {', '.join(skipped)}"
                )
            if spec is None:
                out[name] = outputs
                continue
            pats = spec.get(name, [])
            for p in pats:
                if not any(fnmatch.fnmatchcase(n, p) for n in outputs):
                    raise UserError(
                        f"log.variables.{name}: {p!r} matches no numeric output of {name} (outputs: {', '.join(outputs)})"
                    )
            chosen = [n for n in outputs if any(fnmatch.fnmatchcase(n, p) for p in pats)]
            if chosen:
                out[name] = chosen
        return out

    def _split(self, n: str, names: list[str]) -> tuple[list[str], list[str]]:
        """(doubles, every other type) of instance n's ``names``."""
        fmu = self.system.instances[n]
        return [v for v in names if fmu.var(v).is_double], [v for v in names if not fmu.var(v).is_double]

    def _read_for_limits(self, bounds: dict[str, float]) -> None:
        """Read (besides the logged and connected ones) every double output a finite limit names,
        so a limit holds whatever the run logs."""
        patterns = [p for p, b in bounds.items() if math.isfinite(bound_of(b)[0])]
        extra = {}
        for n, fmu in self.system.instances.items():
            have = set(self.out[n].names)
            add = [
                v
                for v in fmu.names("output")
                if v not in have and fmu.var(v).is_double and any(fnmatch.fnmatchcase(f"{n}.{v}", p) for p in patterns)
            ]
            if add:
                extra[n] = add
        if extra:
            self._build_outputs(extra)

    def _build_outputs(self, extra: dict[str, list[str]] | None = None) -> None:
        """Output buffers: logged outputs first, in channel order, then those only links need (and
        ``extra``: {instance: outputs} only limits need)."""
        inst = self.system.instances
        needed = {n: list(self.channels.get(n, [])) for n in inst}
        for l in self.system.links:
            if l.src_var not in needed[l.src]:
                needed[l.src].append(l.src_var)
        for n, names in (extra or {}).items():
            needed[n] += [v for v in names if v not in needed[n]]
        self.out, self.out_typed = {}, {}
        for n in inst:
            doubles, others = self._split(n, needed[n])
            self.out[n], self.out_typed[n] = RealBatch(inst[n], doubles), inst[n].batch(others)
        self.log_channels = [self._channel(n, names) for n, names in self.channels.items()]

    def _channel(self, n: str, names: list[str]) -> Channel:
        """The log channel of instance ``n``'s logged ``names``: doubles, then the other types."""
        fmu, out, typed_out = self.system.instances[n], self.out[n], self.out_typed[n]
        real, typed = self._split(n, names)
        return Channel(
            instance=n,
            names=real,
            index=[out.names.index(v) for v in real],
            buffer=out.values,
            units=[fmu.var(v).unit for v in real],
            descriptions=[fmu.var(v).description for v in real],
            extra_names=typed,
            extra_index=[typed_out.names.index(v) for v in typed],
            extra_buffer=typed_out.values,
            extra_units=[fmu.var(v).unit for v in typed],
            extra_descriptions=[fmu.var(v).description for v in typed],
            extra_types=[fmu.var(v).type for v in typed],
        )

    # ---- initialization ----------------------------------------------------------------
    def initialize(self) -> dict[str, dict[str, object]]:
        """Set up, apply bindings and run parameters, run the start initializer, exit initialization.

        Returns the start values the initializer applied (empty for ``rest`` and ``settle``).
        """
        sysd = self.system.structure
        inst = self.system.instances
        settle_limit = self.cfg.settle.time_limit if self.cfg.start == "settle" else 0.0
        for n, fmu in inst.items():
            fmu.setup(self.t0, self.t0 + settle_limit + self.nsteps * self.h)
            for p, v in sysd.components[n].parameters.items():
                if p in fmu.variables:  # System has dropped (or refused) the others
                    fmu.set_value(p, v)
            for p, v in self.parameters.get(n, {}).items():
                fmu.set_value(p, v)
        for fmu in inst.values():
            fmu.enter_init()
        applied = {}
        if self.cfg.start in self.initializers:
            applied = self.initializers[self.cfg.start](inst)
            for n, vals in applied.items():
                for p, v in vals.items():
                    inst[n].set_value(p, v)
        for fmu in inst.values():
            fmu.exit_init()
        self.start_values = applied
        defaults = self.default_limits(inst) if self.default_limits else {}
        if self.checks:
            self.warnings += self.checks(inst)
        bounds = {**defaults, **self.cfg.limits}
        self._read_for_limits(bounds)
        self.algorithm = algorithm_for(self.cfg.coupling, bool(self.system.loops))
        plan = self._plan = build_plan(
            self.system, self.out, self.out_typed, self.mult, self.tables, self.cfg, self.algorithm
        )
        self.limits = Limits(plan, bounds, set(self.cfg.limits))
        if self.cfg.start == "settle":
            self.settle_time = settle(plan, self.algorithm, self.cfg.settle, self.t0, self.h)
        return applied

    # ---- stepping -------------------------------------------------------------------
    def run(self, observers: Sequence[Observer] = ()) -> RunResult:
        """Step from start to stop time; observers always see ``finish`` (also on error)."""
        if self._plan is None:
            raise RuntimeError("Simulation.run before initialize")
        observers = self._observers = list(observers)
        failed = self._start(observers)
        if failed is not None:  # the recording cannot even begin (e.g. a full disk)
            return failed
        scheduled = ScheduledEvents(self.cfg.events, self._set_parameter, self.emit, self.h * 1e-3)
        pacer = Pacer(self.cfg.realtime, self.t0, self.h, self._warn) if self.cfg.realtime else None
        samplers: list[Callable[[float, int], None]] = [o.sample for o in observers]
        stepping = Stepping(
            self._plan.instances,
            self.algorithm.communicate,
            [scheduled],
            self.limits.check if self.limits else None,
            samplers,
            self.t0,
            self.h,
            self.settle_time,
            self.cfg.log_every,
            self.nsteps,
            self._point,
            self.stop_requested,
            pacer,
            self._report_fmu_lines,
            lambda: bool(self._fmu_lines),
        )
        fast = self._compiled_loop()
        wall0 = _time.perf_counter()
        try:
            k = stepping.run(fast, lambda: scheduled.next_time, observers)
            status, message = "ok", ""
        except BaseException as e:  # every end of a run is reported; see _ending
            status, message, k = self._ending(e, stepping, samplers)
        result = RunResult(
            status,
            message,
            k,
            k * self.h,
            _time.perf_counter() - wall0,
            *((pacer.overruns, pacer.worst) if pacer is not None else ()),
        )
        self.compiled_points = fast.points if fast is not None else 0
        self._report_fmu_lines()  # those of the failing call or the last block
        if status != "ok":
            self.emit(self.t0 + k * self.h, "INFO" if status == "terminated" else "ERROR", message)
        for o in observers:
            o.finish(result)
        return result

    def _start(self, observers: list[Observer]) -> RunResult | None:
        """Start the observers and announce the run's warnings; the result of a run whose
        recording cannot begin (every observer started is finished), else None."""
        info = RunInfo(
            self.system,
            self.cfg,
            self.log_channels,
            self.h,
            self.t0,
            self.nsteps,
            dict(self.mult),
            self.emit,
            RowLayout,
        )
        started = []
        try:
            for o in observers:
                o.start(info)
                started.append(o)
        except OutputFailure as e:
            result = RunResult("error", str(e), 0, 0.0, 0.0)
            for o in started:
                o.finish(result)
            return result
        for w in self.warnings:
            self.emit(self.t0, "WARNING", w)
        self.fmu_lines = 0
        self._report_fmu_lines()  # those of instantiation and initialization
        if self.cfg.start == "settle":
            self.emit(
                self.t0,
                "INFO",
                f"start = settle: settled after {self.settle_time:.6g} s with events held off "
                f"(FMU time = run time + {self.settle_time:.6g} s)",
            )
        return None

    def _compiled_loop(self) -> FastPath | None:
        """The compiled loop of this run where it can take blocks of points (:attr:`loop` says)."""
        if self.cfg.realtime:  # paced point by point: the Python loop
            self.loop = f"python (real-time pacing x{self.cfg.realtime:g})"
            return None
        if not self.fast_path or self._plan is None:
            return None
        fast, why = FastPath.of(
            self._plan, self.algorithm, self.limits, self.t0, self.h, self.settle_time, self.cfg.log_every, self._point
        )
        self.loop = "compiled" if fast is not None else f"python ({why})"
        return fast

    @staticmethod
    def _ending(e: BaseException, stepping: Stepping, samplers) -> tuple[str, str, int]:
        """(status, message, last point) of a run that ``e`` ended; the point is the one ``e``
        was raised at (its ``step`` where a block or a replay set it)."""
        k = step_of(e, stepping.k)
        if isinstance(e, Terminated):  # a normal end: the point the step reached is logged
            return "terminated", str(e), stepping.end_point(e, samplers)
        if isinstance(e, Diverged):
            return "diverged", str(e), k
        if isinstance(e, Stopped):
            return "interrupted", str(e), k
        if isinstance(e, KeyboardInterrupt):
            return "interrupted", f"interrupted at t = {stepping.t0 + k * stepping.h:.6g} s", k
        if isinstance(e, OutputFailure):  # the recording cannot be written: stop here
            return "error", str(e), k
        if isinstance(e, Exception):  # a failing FMU: report, finish the recording
            return "error", f"{type(e).__name__}: {e}", k
        raise e  # SystemExit and the like are not ends of a run

    def _set_parameter(self, instance: str, variable: str, value: object) -> None:
        self.system.instances[instance].set_value(variable, value)

    def _warn(self, t: float, message: str) -> None:
        """A warning of the run itself (real-time overrun): on the event channel and ``warn_stream``."""
        self.emit(t, "WARNING", message)
        if self.warn_stream is not None:
            print(f"amb-cosim: warning: {message}", file=self.warn_stream, flush=True)

    def emit(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        """Report an event to every observer of the current run (``origin``: an FMU's log line,
        see :meth:`.observer.Observer.event`)."""
        for o in getattr(self, "_observers", ()):
            o.event(t, level, message, origin)
