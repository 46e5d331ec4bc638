"""Fixed-step co-simulation master with per-instance integer step multiples.

At every communication point t_k = t0 + k h:

1. *manipulate*: manipulators apply parameter events and announce events (:mod:`.events`);
2. *communicate*: the coupling algorithm (:mod:`.algorithms`) sets the inputs of the instances
   due at k (k % multiple == 0) and reads their outputs; instances not due hold their last
   outputs (sample and hold);
3. *observe*: observers record t_k (every ``log.every``-th point);
4. *step*: every due instance does ``doStep(t_k, multiple h)`` with its inputs held.

Blocks of points where nothing needs Python (no scheduled event, no input manipulation changing
form -- a running ramp, an event starting or ending --, no algebraic loop; FMI 2.0 FMUs exchanging Reals) run in the compiled loop of :mod:`.fastpath`,
with the same calls in the same order; the observers then sample the block's logged points.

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
from typing import Callable, Mapping

from .algorithms import algorithm_for
from .errors import OutputFailure, Terminated, UserError
from .events import InputManipulator, Manipulator, ScheduledEvents
from .fastpath import FastPath
from .fmu import FmuInstance, RealBatch, accepts
from .input_table import TableInput
from .limits import Limits, bound_of
from .observer import Channel, Observer, RunInfo, RunResult
from .plan import (
    Converted,
    Copy,
    Diverged,
    InputBatch,
    InstancePlan,
    Manipulated,
    StepPlan,
)
from .recording_size import check_recording_size
from .runfile import RunConfig
from .settle import settle
from .system import System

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

    def __init__(self, system: System, cfg: RunConfig, initializers: Mapping[str, Initializer] | None = None,
                 default_limits: DefaultLimits | None = None, checks: Checks | None = None):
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
        self.nsteps = int(round((cfg.stop_time - cfg.start_time) / cfg.step))   # whole: checked by the schema
        if cfg.start not in BUILT_IN_STARTS and cfg.start not in self.initializers:
            known = ", ".join([*BUILT_IN_STARTS, *self.initializers])
            raise UserError(f"{cfg.file}: start = {cfg.start!r} is not known here (known: {known})")
        inst = system.instances
        for name in list(cfg.steps) + list(cfg.parameters):
            if name not in inst:
                raise UserError(f"{cfg.file}: no instance named {name!r} (instances: {', '.join(inst)})")
        self.parameters = self._run_parameters()
        self.mult = {n: cfg.steps.get(n, 1) for n in inst}
        for e in cfg.events:
            if e.instance not in inst:
                raise UserError(f"event {e.describe()}: no instance named {e.instance!r} (instances: {', '.join(inst)})")
            v = inst[e.instance].var(e.variable)
            if e.kind == "parameter":
                if v.causality != "parameter" or v.variability != "tunable":
                    raise UserError(f"event {e.describe()}: {e.instance}.{e.variable} is not a tunable parameter")
            elif v.causality != "input" or v.kind != "real":
                raise UserError(f"event {e.describe()}: {e.instance}.{e.variable} is not a Real/Float input")
        self.tables = self._table_inputs()
        self.channels = self._log_spec()
        self._build_outputs()
        check_recording_size(cfg, self.nsteps, self.log_channels)
        self.start_values: dict[str, dict[str, object]] = {}
        self.settle_time = 0.0          # [s] FMU time spent settling before the run's clock started
        self._plan: StepPlan | None = None
        #: run blocks of points in the compiled loop (:mod:`.fastpath`) where the system allows it
        self.fast_path = True
        #: the communication point being stepped (the compiled loop writes it too): the time of an FMU's log line
        self._point = ctypes.c_long(0)
        #: FMU log lines not reported yet: (t, instance, FMI status, category, message)
        self._fmu_lines: list[tuple[float, str, int, str, str]] = []
        self.fmu_lines = 0              # FMU log lines reported in the last run
        for n, fmu in system.instances.items():
            if cfg.fmu_log:
                fmu.debug_logging()
            self._fmu_lines += [(self.t0, n, *line) for line in fmu.log_lines]
            fmu.log_lines.clear()
            fmu.on_log = self._fmu_logger(n)
        #: which loop stepped the last run: "compiled" or "python (<why>)", and the points it compiled
        self.loop = "python"
        self.compiled_points = 0

    # ---- set-up -----------------------------------------------------------------------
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
            self.emit(t, FMI_LEVEL.get(status, "INFO"), message,
                      {"name": name, "category": category, "status": FMI_STATUS.get(status, str(status))})

    def _run_parameters(self) -> dict[str, dict]:
        """The run file's [parameters]; those a swapped-in FMU lacks are dropped (or refused)."""
        out, dropped = {}, []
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
                    raise UserError(f"{f}: column {col!r}: {n}.{v} is a {var.type} {var.causality}, "
                                    f"not a Real, Integer or Boolean input")
                if (n, v) in connected:
                    l = connected[(n, v)]
                    raise UserError(f"{f}: column {col!r}: {n}.{v} is connected from {l.src}.{l.src_var}; "
                                    f"a table drives unconnected inputs only")
                if (n, v) in by_events or (n, v) in out:
                    raise UserError(f"{f}: column {col!r}: {n}.{v} is driven twice "
                                    f"({'by events' if (n, v) in by_events else 'by two tables'})")
                held = not (var.kind == "real" and var.variability == "continuous")
                out[(n, v)] = TableInput(spec.table.times, spec.table.columns[col], held)
        return out

    def _log_spec(self) -> dict[str, list[str]]:
        inst = self.system.instances
        spec = self.cfg.log_variables
        out = {}
        for name in (spec or {}):
            if name not in inst:
                raise UserError(f"log.variables: no instance named {name!r} (instances: {', '.join(inst)})")
        for name, fmu in inst.items():
            outputs = [n for n in fmu.names("output") if fmu.var(n).kind in ("real", "integer", "boolean")]
            if spec is None:
                out[name] = outputs
                continue
            pats = spec.get(name, [])
            for p in pats:
                if not any(fnmatch.fnmatchcase(n, p) for n in outputs):
                    raise UserError(f"log.variables.{name}: {p!r} matches no numeric output of {name} (outputs: {', '.join(outputs)})")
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
            add = [v for v in fmu.names("output") if v not in have and fmu.var(v).is_double
                   and any(fnmatch.fnmatchcase(f"{n}.{v}", p) for p in patterns)]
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
        self.log_channels = []
        for n, names in self.channels.items():
            fmu = inst[n]
            real, typed = self._split(n, names)
            self.log_channels.append(Channel(
                n, real, [self.out[n].names.index(v) for v in real], self.out[n].values,
                [fmu.var(v).unit for v in real], [fmu.var(v).description for v in real],
                typed, [self.out_typed[n].names.index(v) for v in typed], self.out_typed[n].values,
                [fmu.var(v).unit for v in typed], [fmu.var(v).description for v in typed]))

    def _build_plan(self) -> StepPlan:
        """Input batches per instance (split early/late by the coupling algorithm) and the loops."""
        inst, order = self.system.instances, self.system.order
        pos = {n: i for i, n in enumerate(order)}
        self.algorithm = algorithm_for(self.cfg.coupling, bool(self.system.loops))
        manip: dict[tuple[str, str], list] = {}
        for e in self.cfg.events:
            if e.kind != "parameter":
                manip.setdefault((e.instance, e.variable), []).append(e)
        src_of = {(l.dst, l.dst_var): l for l in self.system.links}
        eps = self.h * 1e-3

        def source(l):
            if inst[l.src].var(l.src_var).is_double:
                return self.out[l.src].values, self.out[l.src].names.index(l.src_var)
            return self.out_typed[l.src].values, self.out_typed[l.src].names.index(l.src_var)

        plans = []
        for n in order:
            ft = not all(d is not None and not d for d in inst[n].feedthrough.values())
            early, late = [], []
            inputs = [v for (d, v) in src_of if d == n] + [v for (d, v) in manip if d == n and (d, v) not in src_of] \
                + [v for (d, v) in self.tables if d == n]
            for v in inputs:
                l = src_of.get((n, v))
                (early if self.algorithm.early(pos[l.src] if l else -1, pos[n], ft) else late).append(v)
            phases = []
            for names in (early, late):
                batches = []
                for names_of_type in self._split(n, names):
                    if not names_of_type:
                        continue
                    batch = inst[n].batch(names_of_type)
                    copies, converted, manipulated = [], [], []
                    for j, v in enumerate(batch.names):
                        l = src_of.get((n, v))
                        src, si = source(l) if l is not None else (None, None)
                        if (n, v) in self.tables:
                            manipulated.append(Manipulated(j, None, None, 0.0, self.tables[(n, v)]))
                        elif (n, v) in manip:
                            base = 0.0 if l is not None else float(inst[n].get_value(v))
                            manipulated.append(Manipulated(j, src, si, base, InputManipulator(manip[(n, v)], eps)))
                        elif l.scale is not None:
                            converted.append(Converted(j, src, si, *l.scale))
                        else:
                            copies.append(Copy(j, src, si))
                    batches.append(InputBatch(batch, copies, converted, manipulated))
                phases.append(batches)
            plans.append(InstancePlan(inst[n], self.out[n], self.out_typed[n], self.mult[n], *phases))
        loops = [[pos[m] for m in lp] for lp in self.system.loops] if self.cfg.coupling != "jacobi" else []
        plan = StepPlan(plans, loops, self.cfg.loop_tolerance, self.cfg.loop_max_iterations)
        self.algorithm.setup(plan)
        return plan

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
                if p in fmu.variables:          # System has dropped (or refused) the others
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
        self._plan = self._build_plan()
        self.limits = Limits(self._plan, bounds, set(self.cfg.limits))
        if self.cfg.start == "settle":
            self.settle_time = settle(self._plan, self.algorithm, self.cfg.settle, self.t0, self.h)
        return applied

    # ---- stepping -------------------------------------------------------------------
    def run(self, observers: list[Observer] = ()) -> RunResult:
        """Step from start to stop time; observers always see ``finish`` (also on error)."""
        if self._plan is None:
            raise RuntimeError("Simulation.run before initialize")
        observers = list(observers)
        self._observers = observers
        info = RunInfo(self.system, self.cfg, self.log_channels, self.h, self.t0, self.nsteps, dict(self.mult),
                       self.emit)
        started = []
        try:
            for o in observers:
                o.start(info)
                started.append(o)
        except OutputFailure as e:          # the recording cannot even begin (e.g. a full disk)
            result = RunResult("error", str(e), 0, 0.0, 0.0)
            for o in started:
                o.finish(result)
            return result
        for w in self.warnings:
            self.emit(self.t0, "WARNING", w)
        self.fmu_lines = 0
        self._report_fmu_lines()            # those of instantiation and initialization
        if self.cfg.start == "settle":
            self.emit(self.t0, "INFO", f"start = settle: settled after {self.settle_time:.6g} s with events held off "
                                       f"(FMU time = run time + {self.settle_time:.6g} s)")
        inst = self.system.instances
        manipulators: list[Manipulator] = [ScheduledEvents(self.cfg.events, lambda n, v, x: inst[n].set_value(v, x), self.emit,
                                        self.h * 1e-3)]
        instances = self._plan.instances
        communicate = self.algorithm.communicate
        h, t0, N, offset = self.h, self.t0, self.nsteps, self.settle_time
        multirate = any(p.multiple != 1 for p in instances)
        every = self.cfg.log_every
        samplers = [o.sample for o in observers]
        before = [m.before_step for m in manipulators]
        check = self.limits.check if self.limits else None
        stop = self.stop_requested
        point = self._point
        fast = None
        if self.cfg.realtime:               # paced point by point: the Python loop
            self.loop = f"python (real-time pacing x{self.cfg.realtime:g})"
        elif self.fast_path:
            fast, why = FastPath.of(self)
            self.loop = "compiled" if fast is not None else f"python ({why})"
        scheduled = manipulators[0]
        status, message, k = "ok", "", 0
        pacer = Pacer(self.cfg.realtime, t0, h, lambda t, m: self.emit(t, "WARNING", m)) if self.cfg.realtime else None
        pace = pacer.wait if pacer is not None else None
        wall0 = _time.perf_counter()
        try:
            while True:
                if fast is not None and k < N and not stop:
                    k1 = fast.block_end(k, N, scheduled.next_time)
                    if k1 > k:              # points k .. k1-1 in the compiled loop
                        fast.run(k, k1, observers, self._report_fmu_lines)
                        k = k1
                        continue
                t = t0 + k * h
                point.value = k
                if pace is not None:
                    pace(t)
                if stop:                    # a signal arrived: stop at this step boundary
                    raise _Stopped(f"stopped by {stop[0]} at t = {t:.9g} s")
                for manipulate in before:
                    manipulate(t)
                due = [p for p in instances if k % p.multiple == 0] if multirate else instances
                communicate(t, due)
                if check is not None:
                    check(t)
                if k % every == 0:
                    for sample in samplers:
                        sample(t, k)
                if k == N:
                    break
                ended = None
                for p in due:
                    try:
                        p.do_step(t + offset, p.multiple * h)
                    except Terminated as e:         # the others still finish the step
                        ended = ended or e
                k += 1
                if self._fmu_lines:
                    self._report_fmu_lines()
                if ended is not None:
                    raise ended
        except Terminated as e:             # a normal end: the point the step reached is logged
            k = getattr(e, "step", k - 1)
            status, message = "terminated", str(e)
            if e.time >= t0 + (k + 1) * h + offset - 1e-6 * h:      # the step was completed
                try:
                    for p in instances:
                        p.read(t0 + (k + 1) * h)
                    if (k + 1) % every == 0:
                        for sample in samplers:
                            sample(t0 + (k + 1) * h, k + 1)
                    k += 1
                except (Diverged, RuntimeError):  # the end point cannot be read: the run ends at the last one
                    pass
        except Diverged as e:
            k = getattr(e, "step", k)
            status, message = "diverged", str(e)
        except _Stopped as e:
            status, message = "interrupted", str(e)
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted at t = {t0 + k * h:.6g} s"
        except OutputFailure as e:          # the recording cannot be written: stop here
            k = getattr(e, "step", k)
            status, message = "error", str(e)
        except Exception as e:  # a failing FMU: report, finish the recording
            k = getattr(e, "step", k)
            status, message = "error", f"{type(e).__name__}: {e}"
        result = RunResult(status, message, k, k * h, _time.perf_counter() - wall0,
                           *((pacer.overruns, pacer.worst) if pacer is not None else ()))
        self.compiled_points = fast.points if fast is not None else 0
        self._report_fmu_lines()            # those of the failing call or the last block
        if status != "ok":
            self.emit(t0 + k * h, "INFO" if status == "terminated" else "ERROR", message)
        for o in observers:
            o.finish(result)
        return result

    def emit(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        """Report an event to every observer of the current run (``origin``: an FMU's log line,
        see :meth:`.observer.Observer.event`)."""
        for o in getattr(self, "_observers", ()):
            o.event(t, level, message, origin)


class Pacer:
    """Real-time pacing: point k of a run waits until wall-clock ``start + (t_k - t0) / factor``.
    A point reached later than that by more than one macro step (and at least :data:`JITTER`, the
    operating system's scheduling jitter) is an overrun; the first is reported (``warn``), all are
    counted with the worst lateness [s]."""

    #: lateness below this is the scheduler's, not the loop's [s]
    JITTER = 5e-3

    def __init__(self, factor: float, t0: float, h: float, warn: Callable[[float, str], None]):
        self.factor, self.t0, self.warn = factor, t0, warn
        self.tolerance = max(h / factor, self.JITTER)
        self.start = _time.perf_counter()
        self.overruns, self.worst = 0, 0.0

    def wait(self, t: float) -> None:
        target = self.start + (t - self.t0) / self.factor
        late = _time.perf_counter() - target
        if late < 0.0:
            _time.sleep(-late)
        elif late > self.tolerance:
            if not self.overruns:
                self.warn(t, f"real time x{self.factor:g}: the run cannot keep up (t = {t:.6g} s reached "
                             f"{late * 1e3:.3g} ms late); it goes on as fast as it can, overruns are counted")
            self.overruns += 1
            self.worst = max(self.worst, late)


class _Stopped(Exception):
    """A stop requested by a signal, raised at a communication point."""
