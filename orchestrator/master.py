"""Fixed-step co-simulation master with per-instance integer step multiples.

At every communication point t_k = t0 + k h (``coupling = "gauss-seidel"``, the default):

1. *propagate*: in feedthrough order, each instance due at k (k % N == 0) gets the inputs
   whose sources are already evaluated (plus event manipulations), then its outputs are read;
   inputs fed from instances later in the order (no feedthrough) are set afterwards. The
   outputs at t_k are therefore consistent, and instances not due hold their last outputs
   (sample and hold);
2. *observe*: observers record t_k (every N-th step for logging);
3. *step*: every due instance does ``doStep(t_k, N h)`` with its inputs held.

This is the zero-order-hold sampled interconnection: a linear loop co-simulated this way is
exactly the discrete-time loop of the components' exact discretizations.

``coupling = "jacobi"`` is the scheme of libcosim's and ecos' fixed-step algorithms: at t_k
every due instance's outputs are read first (feedthrough outputs therefore still see the
inputs of the previous step), then every input is set from them, then all step. Each direct
feedthrough link then adds one macro step of delay; use it to compare with those masters.
"""
from __future__ import annotations

import fnmatch
import math
import time as _time
from dataclasses import dataclass, field

from .equilibrium import levitated_start
from .errors import UserError
from .events import InputManipulator, active_at
from .fmu import RealBatch
from .runfile import Event, RunConfig
from .system import System


@dataclass
class Channel:
    """What is logged of one instance: names and positions in its output buffer."""

    instance: str
    names: list[str]
    index: list[int]
    buffer: object          # the RealBatch values buffer of the instance's outputs
    units: list[str] = field(default_factory=list)
    descriptions: list[str] = field(default_factory=list)
    # logged Integer/Boolean/Float32 outputs: names, positions in the typed output buffer
    extra_names: list[str] = field(default_factory=list)
    extra_index: list[int] = field(default_factory=list)
    extra_buffer: list = field(default_factory=list)
    extra_units: list[str] = field(default_factory=list)
    extra_descriptions: list[str] = field(default_factory=list)


@dataclass
class RunResult:
    status: str             # "ok", "diverged", "error", "interrupted"
    message: str
    steps: int
    sim_time: float         # simulated duration [s]
    wall_time: float        # [s]

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf


class Observer:
    """Records or reports a run. All hooks are optional."""

    def start(self, sim: "Simulation") -> None: ...
    def sample(self, t: float, k: int) -> None: ...
    def event(self, t: float, level: str, message: str) -> None: ...
    def finish(self, result: RunResult) -> None: ...


class Simulation:
    """A configured run of a loaded system."""

    def __init__(self, system: System, cfg: RunConfig):
        self.system = system
        self.cfg = cfg
        self.h = cfg.step
        self.t0 = cfg.start_time
        self.nsteps = int(round((cfg.stop_time - cfg.start_time) / cfg.step))
        if abs(self.nsteps * cfg.step - (cfg.stop_time - cfg.start_time)) > 1e-9 * cfg.step * max(self.nsteps, 1):
            raise UserError(f"stop_time - start_time = {cfg.stop_time - cfg.start_time:g} s is not a whole number of steps of {cfg.step:g} s")
        inst = system.instances
        for name in list(cfg.steps) + list(cfg.parameters):
            if name not in inst:
                raise UserError(f"{cfg.file}: no instance named {name!r} (instances: {', '.join(inst)})")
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
        self.channels = self._log_spec()
        self._build_buffers()
        self.observers: list[Observer] = []

    # ---- set-up -----------------------------------------------------------------------
    def _log_spec(self) -> dict[str, list[str]]:
        inst = self.system.instances
        spec = self.cfg.log_variables
        out = {}
        for name, fmu in inst.items():
            outputs = [n for n in fmu.names("output") if fmu.var(n).kind in ("real", "integer", "boolean")]
            if spec is None:
                out[name] = outputs
                continue
            pats = spec.get(name, [])
            chosen = [n for n in outputs if any(fnmatch.fnmatchcase(n, p) for p in pats)]
            for p in pats:
                if not any(fnmatch.fnmatchcase(n, p) for n in outputs):
                    raise UserError(f"log.variables.{name}: {p!r} matches no numeric output of {name} (outputs: {', '.join(outputs)})")
            if chosen:
                out[name] = chosen
        for name in (spec or {}):
            if name not in inst:
                raise UserError(f"log.variables: no instance named {name!r} (instances: {', '.join(inst)})")
        return out

    def _build_buffers(self) -> None:
        inst = self.system.instances
        pos = {n: i for i, n in enumerate(self.system.order)}

        def is_double(n: str, v: str) -> bool:
            return inst[n].var(v).is_double

        def split(n: str, names: list[str]) -> tuple[list[str], list[str]]:
            """(doubles, every other type) of instance n's ``names``."""
            return [v for v in names if is_double(n, v)], [v for v in names if not is_double(n, v)]

        # logged outputs first, in channel order (a recorder then takes one slice), then the
        # outputs only links need; doubles in a RealBatch, every other type in a TypedBatch
        needed = {n: list(self.channels.get(n, [])) for n in inst}
        for l in self.system.links:
            if l.src_var not in needed[l.src]:
                needed[l.src].append(l.src_var)
        self.out, self.out_typed = {}, {}
        for n in inst:
            doubles, others = split(n, needed[n])
            self.out[n], self.out_typed[n] = RealBatch(inst[n], doubles), inst[n].batch(others)
        manip: dict[tuple[str, str], list[Event]] = {}
        for e in self.cfg.events:
            if e.kind != "parameter":
                manip.setdefault((e.instance, e.variable), []).append(e)
        early: dict[str, list[str]] = {n: [] for n in inst}
        late: dict[str, list[str]] = {n: [] for n in inst}
        src_of: dict[tuple[str, str], object] = {}
        # an instance whose outputs depend on no input takes all its inputs in one late batch;
        # with Jacobi coupling every input is set after all outputs are read: one batch too
        jacobi = self.cfg.coupling == "jacobi"
        no_ft = {n for n in inst if all(d is not None and not d for d in inst[n].feedthrough.values())}
        for l in self.system.links:
            src_of[(l.dst, l.dst_var)] = l
            is_early = pos[l.src] < pos[l.dst] and l.dst not in no_ft and not jacobi
            (early if is_early else late)[l.dst].append(l.dst_var)
        # manipulated inputs without a connection start from their initial (base) values
        self._unconnected = [(n, v) for (n, v) in manip if (n, v) not in src_of]
        for n, v in self._unconnected:
            (late if n in no_ft or jacobi else early)[n].append(v)

        def source(l):
            """(buffer, index) of a link's source value."""
            if is_double(l.src, l.src_var):
                return self.out[l.src].values, self.out[l.src].names.index(l.src_var)
            return self.out_typed[l.src].values, self.out_typed[l.src].names.index(l.src_var)

        # per instance and phase (early, late): batches, each with plain copies (dst index, src
        # buffer, src index), unit-converted copies (+ a, b) and manipulated inputs (dst index,
        # src buffer or None, src index, manipulator)
        self.early, self.late, self._plans = {}, {}, {n: [] for n in inst}
        eps = self.h * 1e-3
        for n in inst:
            for phase, names in (("early", early[n]), ("late", late[n])):
                doubles, others = split(n, names)
                batches = [RealBatch(inst[n], doubles), inst[n].batch(others)]
                getattr(self, phase)[n] = batches
                entries = []
                for batch in batches:
                    copy, scaled, manips = [], [], []
                    for j, v in enumerate(batch.names):
                        l = src_of.get((n, v))
                        src, si = source(l) if l is not None else (None, None)
                        if (n, v) in manip:
                            manips.append((j, src, si, InputManipulator(manip[(n, v)], eps)))
                        elif l is not None and l.scale is not None:
                            scaled.append((j, src, si, *l.scale))
                        elif l is not None:
                            copy.append((j, src, si))
                    if batch.n:
                        entries.append((batch, copy, scaled, manips))
                self._plans[n].append(entries)
        self._param_events = sorted((e for e in self.cfg.events if e.kind == "parameter"), key=lambda e: e.time)
        self._announce = sorted(self.cfg.events, key=lambda e: e.time)
        self.log_channels = []
        for n, names in self.channels.items():
            fmu = inst[n]
            real, typed = split(n, names)
            self.log_channels.append(Channel(
                n, real, [self.out[n].names.index(v) for v in real], self.out[n].values,
                [fmu.var(v).unit for v in real], [fmu.var(v).description for v in real],
                typed, [self.out_typed[n].names.index(v) for v in typed], self.out_typed[n].values,
                [fmu.var(v).unit for v in typed], [fmu.var(v).description for v in typed]))

    # ---- initialization ----------------------------------------------------------------
    def initialize(self) -> dict[str, dict[str, object]]:
        """Set up, apply bindings and run parameters, solve the start, exit initialization.

        Returns the start values applied by the levitated start (empty for ``rest``).
        """
        sysd = self.system.structure
        inst = self.system.instances
        for n, fmu in inst.items():
            fmu.setup(self.t0, self.t0 + self.nsteps * self.h)
            for p, v in sysd.components[n].parameters.items():
                fmu.set_value(p, v)
            for p, v in self.cfg.parameters.get(n, {}).items():
                var = fmu.var(p)
                if var.causality not in ("parameter", "input"):
                    raise UserError(f"parameters.{n}.{p}: {p} is an {var.causality}, not a parameter or input")
                fmu.set_value(p, v)
        for fmu in inst.values():
            fmu.enter_init()
        applied = {}
        if self.cfg.start == "levitated":
            applied = levitated_start(inst)
            for n, vals in applied.items():
                for p, v in vals.items():
                    inst[n].set_value(p, v)
        # start values of manipulated unconnected inputs are their base values
        self._base = {(n, v): float(inst[n].get_value(v)) for n, v in self._unconnected}
        for fmu in inst.values():
            fmu.exit_init()
        self.start_values = applied
        return applied

    # ---- stepping -------------------------------------------------------------------
    def run(self, observers: list[Observer] = ()) -> RunResult:
        """Step from start to stop time; observers always see ``finish`` (also on error)."""
        self.observers = list(observers)
        for o in self.observers:
            o.start(self)
        inst = self.system.instances
        order = self.system.order
        h, t0, N = self.h, self.t0, self.nsteps
        n_inst = len(order)
        mult = [self.mult[n] for n in order]
        fmus = [inst[n] for n in order]
        names = [self.out[n].names for n in order]
        # manipulated unconnected inputs start from their initial values (bases)
        plans = []
        for n in order:
            entry = []
            for phase in self._plans[n]:
                entry.append([(batch.values, copy, scaled,
                               [(j, src, si, self._base.get((n, batch.names[j]), 0.0), m) for j, src, si, m in manips],
                               batch.set) for batch, copy, scaled, manips in phase])
            plans.append(entry)
        gets = [self.out[n].get for n in order]
        tgets = [self.out_typed[n].get if self.out_typed[n].n else None for n in order]
        steps = [f.do_step for f in fmus]
        all_due = list(range(n_inst))
        multirate = any(m != 1 for m in mult)
        params = list(self._param_events)
        announce = list(self._announce)
        eps = h * 1e-3
        next_param = params[0].time - eps if params else math.inf
        next_announce = announce[0].time - eps if announce else math.inf
        every = self.cfg.log_every
        sample = [o.sample for o in self.observers]
        isfinite = math.isfinite
        jacobi = self.cfg.coupling == "jacobi"

        def apply(entries, t):
            """Set one phase's inputs: copies, unit conversions, manipulations."""
            for dst, copy, scaled, manip, setter in entries:
                for j, src, si in copy:
                    dst[j] = src[si]
                for j, src, si, a, b in scaled:
                    dst[j] = a * src[si] + b
                for j, src, si, b, m in manip:
                    dst[j] = m(t, src[si] if src is not None else b)
                setter()

        def check(i, vals):
            if not isfinite(sum(vals[:])):         # a slice converts in C, 5x faster than iterating
                bad = [nm for nm, x in zip(names[i], vals) if not isfinite(x)]
                raise _Diverged(f"{order[i]} output(s) {', '.join(bad)} not finite at t = {t:.9g} s")

        def outputs(i):
            """Read instance i's outputs (Real ones checked to be finite)."""
            check(i, gets[i]())
            if tgets[i] is not None:
                tgets[i]()

        # algebraic loops (System.loops, allowed by the run file): evaluated as blocks
        blocks = None
        if self.system.loops and not jacobi:
            loop_of = {n: lp for lp in self.system.loops for n in lp}
            blocks, seen = [], set()
            for i, n in enumerate(order):
                if n not in loop_of:
                    blocks.append(([i], False))
                elif n not in seen:
                    blocks.append(([order.index(m) for m in loop_of[n]], True))
                    seen |= set(loop_of[n])
        rtol, max_it = self.cfg.loop_tolerance, self.cfg.loop_max_iterations

        def iterate(members, t):
            """Fixed-point (Gauss-Seidel) iteration of a loop's outputs at one communication point."""
            prev = None
            for _ in range(max_it):
                for i in members:
                    apply(plans[i][0], t)
                    outputs(i)
                for i in members:
                    apply(plans[i][1], t)       # the links that close the loop
                now = [x for i in members for x in self.out[order[i]].values]
                if prev is not None and all(abs(a - b) <= rtol * max(abs(a), abs(b)) + 1e-300
                                            for a, b in zip(now, prev)):
                    return
                prev = now
            raise _Diverged(f"algebraic loop {' -> '.join(order[i] for i in members)} did not converge in "
                            f"{max_it} iterations (relative tolerance {rtol:g}) at t = {t:.9g} s")

        status, message = "ok", ""
        wall0 = _time.perf_counter()
        k = 0
        try:
            for k in range(N + 1):
                t = t0 + k * h
                if t >= next_announce:
                    while announce and active_at(announce[0], t, eps):
                        self._event(t, "INFO", announce.pop(0).describe())
                    next_announce = announce[0].time - eps if announce else math.inf
                if t >= next_param:
                    while params and active_at(params[0], t, eps):
                        e = params.pop(0)
                        inst[e.instance].set_value(e.variable, e.args["value"])
                    next_param = params[0].time - eps if params else math.inf
                due = [i for i in all_due if k % mult[i] == 0] if multirate else all_due
                if jacobi:
                    for i in due:
                        outputs(i)
                    for i in due:
                        apply(plans[i][0], t)
                        apply(plans[i][1], t)
                elif blocks is None:
                    for i in due:
                        apply(plans[i][0], t)
                        outputs(i)
                    for i in due:
                        apply(plans[i][1], t)
                else:
                    due_set = set(due)
                    for blk, is_loop in blocks:
                        members = [i for i in blk if i in due_set]
                        if is_loop:
                            iterate(members, t)
                        elif members:
                            apply(plans[members[0]][0], t)
                            outputs(members[0])
                    for i in due:
                        apply(plans[i][1], t)
                if k % every == 0:
                    for s in sample:
                        s(t, k)
                if k == N:
                    break
                for i in due:
                    steps[i](t, mult[i] * h)
        except _Diverged as e:
            status, message = "diverged", str(e)
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted at t = {t0 + k * h:.6g} s"
        except Exception as e:  # a failing FMU: report, finish the recording
            status, message = "error", f"{type(e).__name__}: {e}"
        wall = _time.perf_counter() - wall0
        result = RunResult(status, message, k, k * h, wall)
        if status != "ok":
            self._event(t0 + k * h, "ERROR" if status != "interrupted" else "WARNING", message)
        for o in self.observers:
            o.finish(result)
        return result

    def _event(self, t: float, level: str, message: str) -> None:
        for o in self.observers:
            o.event(t, level, message)


class _Diverged(Exception):
    pass
