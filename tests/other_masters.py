"""Run an exported ``.ssp`` in two third-party masters: libcosim (libcosimpy) and ecos (ecospy).

Used by the tests and by ``benchmarks/masters_speed.py``. Both masters are fixed-step Jacobi
schemes: every FMU steps, then outputs are transferred to inputs. A rectangular force pulse
(``pulse = (instance, variable, t_on, duration, amplitude)``) is applied the way our
``impulse`` event is: set before the step that starts at ``t_on`` and reset before the step
that starts at ``t_on + duration``.
"""
from __future__ import annotations

import ctypes
import os
import sys
import time

import numpy as np


def _steps(t: float, h: float) -> int:
    return int(round(t / h))


def run_libcosim(ssp, step: float, n: int, record: list[tuple[str, str]], pulse=None,
                 final: list[tuple[str, str]] = ()) -> dict:
    """{(instance, variable): array of n values after steps 1..n, "wall": seconds stepping,
    "final": {(instance, variable): value after step n} for ``final``}.

    Without ``record`` the steps between pulse edges go in one call (for timing).
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * 1e9)))   # step in ns
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)

    def ref(inst, var):
        i = ex.slave_index_from_instance_name(inst)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}[var]
        return i, vr

    refs = [ref(*r) for r in record]
    out = {r: np.empty(n) for r in record}
    events = {}
    if pulse:
        inst, var, t_on, dur, amp = pulse
        i, vr = ref(inst, var)
        events = {_steps(t_on, step): (i, vr, amp), _steps(t_on + dur, step): (i, vr, 0.0)}
    wall = 0.0
    k = 0
    while k < n:
        if k in events:
            i, vr, v = events[k]
            man.slave_real_values(i, [vr], [v])
        nxt = min([e for e in events if e > k] + [n]) if not record else k + 1
        t0 = time.perf_counter()
        ex.step(nxt - k)
        wall += time.perf_counter() - t0
        for r, (i, vr) in zip(record, refs):
            out[r][k] = obs.last_real_values(i, [vr])[0]
        k = nxt
    out["final"] = {r: obs.last_real_values(*ref(*r)[:1], [ref(*r)[1]])[0] for r in final}
    ex.stop()
    out["wall"] = wall
    return out


def load_ecospy():
    """Import ecospy; its library needs TBB, which the ``tbb`` package puts in <venv>/lib."""
    lib = os.path.join(sys.prefix, "lib", "libtbb.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    import ecospy
    return ecospy


def run_ecos(ssp, step: float, n: int, record: list[tuple[str, str]], pulse=None, parameter_set="run",
             final: list[tuple[str, str]] = ()) -> dict:
    """As :func:`run_libcosim`, in ecos; applies the exported parameter set by name."""
    ecospy = load_ecospy()
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=step)
    sim.init(parameter_set=parameter_set)
    out = {r: np.empty(n) for r in record}
    ids = [f"{i}::{v}" for i, v in record]
    events = {}
    if pulse:
        inst, var, t_on, dur, amp = pulse
        events = {_steps(t_on, step): amp, _steps(t_on + dur, step): 0.0}
        pid = f"{inst}::{var}"
    wall = 0.0
    k = 0
    while k < n:
        if k in events:
            sim.set_real(pid, events[k])
        nxt = min([e for e in events if e > k] + [n]) if not record else k + 1
        t0 = time.perf_counter()
        sim.step(nxt - k)
        wall += time.perf_counter() - t0
        for r, ident in zip(record, ids):
            out[r][k] = sim.get_real(ident)
        k = nxt
    out["final"] = {r: sim.get_real(f"{r[0]}::{r[1]}") for r in final}
    sim.terminate()
    out["wall"] = wall
    return out
