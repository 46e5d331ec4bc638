"""``amb-cosim design-servo``: the robust H-infinity state feedback of a voltage-input machine
(the MBC500) from its data, written as the machine's ``servo`` data file.

Reads the machine's plant (plant.toml), the polytope (machine.toml ``[uncertainty]``) and the
design settings (``[lmi]``, ``[servo]`` for the sample period and discretization), runs
:func:`components.voltage_amb.robust_servo_design` and writes F (4 x 12), G (4 x 4), the
certified gamma and the settings it came from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ....components.voltage_amb import VoltageAmbModel, polytope, robust_servo_design
from ....models import Machine


def _matrix(rows: np.ndarray) -> str:
    return "[\n" + "".join("  [" + ", ".join(repr(float(x)) for x in r) + "],\n" for r in rows) + "]"


def design_servo(m: Machine, out: Path | str) -> dict:
    """Design for machine ``m`` and write ``out`` (TOML); returns the figures of the design."""
    plant = VoltageAmbModel.from_dict(m.load("plant"))
    lmi, servo = m.section("lmi"), m.section("servo")
    u_max = m.load("plant")["amplifier"]["V_max"]
    d = robust_servo_design(plant, m.section("uncertainty"), lmi, u_max)
    worst = max(
        float(np.max(np.linalg.eigvals(A + B @ d.K).real)) for A, B in polytope(plant, m.section("uncertainty"))
    )
    Path(out).write_text(
        f"# H-infinity state feedback u = F x + G v of the integral servo (Kim, Jung, Yang 2000, Eq 21, 25,\n"
        f"# 31-32), designed by `amb-cosim design-servo` over machine.toml [uncertainty] with [lmi]:\n"
        f"# alpha = {lmi['alpha']} 1/s, coil voltages within {u_max} V from a {lmi['initial_gap']} m levitation.\n"
        f"# x = [g_l1, g_r1, g_l3, g_r3, their rates, the coil currents] (m, m/s, A), v = integrated error (m s).\n"
        f"gamma = {d.gamma!r}               # certified bound on |G_we|_inf over the polytope\n"
        f"slowest_pole = {worst!r}          # [1/s] largest real part over the vertices\n"
        f"Ts = {servo['sample_period']!r}   # [s] sample period of the controller FMU\n"
        f'method = "{servo["method"]}"    # discretization of the integrator\n'
        f"F = {_matrix(d.K[:, :12])}\n"
        f"G = {_matrix(d.K[:, 12:])}\n"
    )
    return {"gamma": d.gamma, "slowest_pole": worst, "file": Path(out)}
