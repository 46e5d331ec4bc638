"""Run a run file end to end: load, initialize, step, record, summarize.

The engine runs anyone's FMUs as they are. What an application adds (the AMB layer: where our
own FMUs come from, the ``levitated`` start, saturation and contact events) comes in as
:class:`Extensions`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

from .config.runfile import RunConfig, read_run
from .errors import FmuFailure, OutputFailure, UserError
from .load.ssp import read_ssd
from .load.system import Resolver, System
from .observe.mcap_log import McapRecorder
from .observe.observer import Observer, RunResult
from .observe.summary import FmuLogPrinter
from .step.master import Checks, DefaultLimits, Initializer, Simulation
from .step.signals import deferred_signals


@dataclass(frozen=True)
class Extensions:
    """What an application adds to the engine; every part is optional."""

    resolve: Resolver | None = None  # FMUs whose source is not a file
    native_resolve: Resolver | None = None  # the same, native builds (run file: native = true)
    initializers: Mapping[str, Initializer] = field(default_factory=dict)  # start = "<name>"
    observers: Callable[[], list[Observer]] = list  # extra observers of every run
    limits: DefaultLimits | None = None  # default [limits] of a system
    checks: Checks | None = None  # warnings about a loaded system


def summary_dict(cfg: RunConfig, result: RunResult, observers: list[Observer], settle_time: float = 0.0) -> dict:
    """The summary of a run: what any run has, then the figures of every observer that has
    ``figures()`` (e.g. an application's run statistics)."""
    out = {
        "status": result.status,
        "message": result.message,
        "steps": result.steps,
        "step": cfg.step,
        "sim_time": result.sim_time,
        "wall_time": result.wall_time,
        "real_time_factor": result.real_time_factor,
        "settle_time": settle_time,
        "realtime": cfg.realtime,
        "overruns": result.overruns,
        "worst_lateness": result.worst_lateness,
    }
    for o in observers:
        if hasattr(o, "figures"):
            out.update(o.figures())
    return out


def load(
    cfg: RunConfig,
    swap: dict[str, Path] | None = None,
    extensions: Extensions = Extensions(),
    strict: bool = False,
    external_fmus: bool = False,
    reuse: bool = False,
) -> Simulation:
    """Load the system of ``cfg`` and return an initialized :class:`Simulation`.

    ``swap`` (instance -> FMU path) replaces components over the run file's ``[swap]``;
    ``strict`` refuses bindings and run parameters a swapped-in FMU does not have;
    ``external_fmus`` allows .ssd sources outside the system's folder, ``reuse`` keeps the FMUs
    unpacked for the next load in this process (see :class:`System`).
    """
    structure = read_ssd(cfg.system)
    resolve = extensions.native_resolve if cfg.native and extensions.native_resolve else extensions.resolve
    system = System(
        structure,
        resolve=resolve,
        swap={**cfg.swap, **(swap or {})},
        allow_loops=cfg.coupling == "jacobi" or cfg.algebraic_loops == "iterate",
        strict=strict,
        max_variables=cfg.max_fmu_variables,
        external_fmus=external_fmus,
        reuse=reuse,
    )
    try:
        sim = Simulation(system, cfg, extensions.initializers, extensions.limits, extensions.checks)
        sim.initialize()
    except RuntimeError as e:  # an FMU call failed while initializing
        system.close()
        raise FmuFailure(f"initialization failed: {e}") from None
    except BaseException:
        system.close()
        raise
    return sim


def check_output(path: Path, inputs: Sequence[Path] = (), new_folder: bool = False) -> None:
    """Refuse an output path before anything is loaded: a directory, anything but a regular file
    (a FIFO would block, a device would be replaced), one of the run's ``inputs`` (the same file
    by path or inode: an output must never destroy what the run reads), a missing folder (unless
    ``new_folder``: it is made) or a place that cannot be written."""
    if path.is_dir():
        raise UserError(f"output {path} is a directory; give a file name, e.g. {path / 'run.mcap'}")
    if path.exists() and not path.is_file():
        raise UserError(f"output {path} is not a regular file (a FIFO, device or socket); give a file name")
    for f in inputs:
        if path.resolve() == f.resolve() or (path.exists() and f.exists() and path.samefile(f)):
            raise UserError(f"output {path} is an input of the run ({f}); give another file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        if new_folder and not parent.exists():
            return
        raise UserError(f"output {path}: the folder {parent} does not exist")
    existed = path.exists()
    try:
        with open(path, "ab"):
            pass
    except OSError as e:
        raise UserError(f"output {path}: not writable ({e.strerror})") from None
    if not existed:
        path.unlink()


def run_inputs(cfg: RunConfig) -> list[Path]:
    """The files a run reads before loading: the run file, its system, swapped-in FMUs, input tables."""
    return [cfg.file, cfg.system, *cfg.swap.values(), *(t.table.file for t in cfg.inputs)]


def run_file(
    run: Path | str,
    output: Path | str | None = None,
    observers: Sequence[Observer] = (),
    swap: dict[str, Path] | None = None,
    extensions: Extensions = Extensions(),
    strict: bool = False,
    start: str | None = None,
    warn=sys.stderr,
    stop: list[str] | None = None,
    fast_path: bool = True,
    realtime: float | None = None,
    fmu_log: bool = False,
    external_fmus: bool = False,
) -> tuple[dict, Path]:
    """Run ``run`` (a run TOML) and write its MCAP; returns (summary dict, MCAP path).

    ``start`` overrides the run file's ``start`` (e.g. ``"settle"`` for a swapped-in FMU),
    ``realtime`` its real-time pacing factor, ``fmu_log`` switches the FMUs' debug logging on
    (as the run-file key). The rest is :func:`run_config`.
    """
    cfg = read_run(run)
    if start is not None:
        cfg.start = start
    if realtime is not None:
        cfg.realtime = realtime
    cfg.fmu_log = cfg.fmu_log or fmu_log
    out = Path(output) if output else (cfg.output or Path(Path(run).stem + ".mcap"))
    return run_config(cfg, out, observers, swap, extensions, strict, warn, stop, fast_path, external_fmus)


def run_config(
    cfg: RunConfig,
    out: Path,
    observers: Sequence[Observer] = (),
    swap: dict[str, Path] | None = None,
    extensions: Extensions = Extensions(),
    strict: bool = False,
    warn=sys.stderr,
    stop: list[str] | None = None,
    fast_path: bool = True,
    external_fmus: bool = False,
) -> tuple[dict, Path]:
    """Run a checked run configuration and write its MCAP ``out``; returns (summary dict, MCAP path).

    Warnings (e.g. dropped bindings of a swapped-in FMU) go to ``warn`` (a text stream, or None)
    and onto the recording's event channel; so do the FMUs' log lines with ``cfg.fmu_log``
    (without it their warnings and errors go onto the event channel only). The output path is checked before any FMU is
    loaded; SIGINT/SIGTERM stop the run at the next communication point with the recording
    finished (``summary["signal"]`` names the signal); ``stop`` is the list a caller's
    :func:`deferred_signals` fills (else the handlers are installed here); ``fast_path`` False keeps
    every point in the Python loop (:mod:`.fastpath`); ``external_fmus`` as in :func:`load`. A failing FMU raises :class:`FmuFailure`
    after the recording is finished; a recording that cannot be written (disk full) stops the run
    and raises :class:`OutputFailure`, the chunks written so far left for ``recover``.
    """
    out = Path(out)
    check_output(out, run_inputs(cfg) + [Path(p) for p in (swap or {}).values()])
    own = stop is None  # the caller (the CLI) may have installed the handlers already
    if stop is None:
        stop = []
    with deferred_signals(stop) if own else nullcontext():
        sim = load(cfg, swap=swap, extensions=extensions, strict=strict, external_fmus=external_fmus)
        sim.stop_requested = stop  # a signal during loading stops the run before its first step
        sim.fast_path = fast_path
        sim.warn_stream = warn
        try:
            check_output(out, [inst.path for inst in sim.system.instances.values()])  # the FMUs the .ssd named
            if warn is not None:
                for w in sim.warnings:
                    print(f"amb-cosim: warning: {w}", file=warn)
            recorder = McapRecorder(out, encoding=cfg.log_encoding)
            printer = [FmuLogPrinter(warn)] if cfg.fmu_log and warn is not None else []
            added = [*extensions.observers(), *observers]
            result = sim.run([recorder, *added, *printer])
        finally:
            sim.system.close()
    if recorder.error:
        kept = (
            f"`amb-cosim recover {out} -o fixed.mcap` salvages every complete chunk"
            if out.is_file() and out.stat().st_size > 0
            else "nothing of the recording was kept"
        )
        raise OutputFailure(f"{recorder.error}; the run stopped at t = {result.sim_time:.9g} s; {kept}")
    if result.status == "error":
        raise FmuFailure(f"run failed: {result.message} (partial recording in {out})")
    summary = summary_dict(cfg, result, added, sim.settle_time)
    summary["loop"] = sim.loop
    summary["fmu_log_lines"], summary["fmu_log"] = sim.fmu_lines, cfg.fmu_log  # FMU log lines on /events
    summary["signal"] = stop[0] if stop and result.status == "interrupted" else None
    return summary, out
