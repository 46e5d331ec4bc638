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


def _drive(n: int, step, pulse_step: float, pulse, set_pulse, read, record, final) -> dict:
    """The stepping loop both masters share: ``step(m)`` advances m steps, ``set_pulse(v)`` sets
    the pulsed input, ``read((instance, variable))`` returns a value."""
    events = {}
    if pulse:
        _, _, t_on, dur, amp = pulse
        events = {int(round(t_on / pulse_step)): amp, int(round((t_on + dur) / pulse_step)): 0.0}
    out = {r: np.empty(n) for r in record}
    wall = 0.0
    k = 0
    while k < n:
        if k in events:
            set_pulse(events[k])
        nxt = min([e for e in events if e > k] + [n]) if not record else k + 1
        t0 = time.perf_counter()
        step(nxt - k)
        wall += time.perf_counter() - t0
        for r in record:
            out[r][k] = read(r)
        k = nxt
    out["final"] = {r: read(r) for r in final}
    out["wall"] = wall
    return out


def run_libcosim(
    ssp,
    step: float,
    n: int,
    record: list[tuple[str, str]],
    pulse=None,
    final: list[tuple[str, str]] = (),
    kinds: dict | None = None,
) -> dict:
    """{(instance, variable): array of n values after steps 1..n, "wall": seconds stepping,
    "final": {(instance, variable): value after step n} for ``final``}.

    Without ``record`` the steps between pulse edges go in one call (for timing). ``kinds``:
    {(instance, variable): "integer" or "boolean"} for the values that are not reals.
    """
    kinds = kinds or {}
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * 1e9)))  # step in ns
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    refs = {}

    def ref(r):
        if r not in refs:
            i = ex.slave_index_from_instance_name(r[0])
            refs[r] = i, {v.name.decode(): v.reference for v in ex.slave_variables(i)}[r[1]]
        return refs[r]

    def set_pulse(v):
        i, vr = ref(pulse[:2])
        man.slave_real_values(i, [vr], [v])

    def read(r):
        i, vr = ref(r)
        get = {"integer": obs.last_integer_values, "boolean": obs.last_boolean_values}.get(
            kinds.get(r), obs.last_real_values
        )
        return get(i, [vr])[0]

    out = _drive(n, ex.step, step, pulse, set_pulse, read, record, final)
    ex.stop()
    return out


def load_ecospy():
    """Import ecospy; its library needs TBB, which the ``tbb`` package puts in <venv>/lib."""
    lib = os.path.join(sys.prefix, "lib", "libtbb.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    import ecospy

    return ecospy


def run_ecos(
    ssp,
    step: float,
    n: int,
    record: list[tuple[str, str]],
    pulse=None,
    parameter_set="run",
    final: list[tuple[str, str]] = (),
    kinds: dict | None = None,
) -> dict:
    """As :func:`run_libcosim`, in ecos; applies the exported parameter set by name."""
    ecospy = load_ecospy()
    kinds = kinds or {}
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=step)
    sim.init(parameter_set=parameter_set)

    def read(r):
        get = {"integer": sim.get_integer, "boolean": sim.get_bool}.get(kinds.get(r), sim.get_real)
        return get(f"{r[0]}::{r[1]}")

    out = _drive(n, sim.step, step, pulse, lambda v: sim.set_real(f"{pulse[0]}::{pulse[1]}", v), read, record, final)
    sim.terminate()
    return out
