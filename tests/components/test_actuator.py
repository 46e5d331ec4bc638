"""Actuator component: Eq 2-3 in linear mode; limits, linearization and capacity when nonlinear."""

import dataclasses
import math

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import Actuator, ActuatorParams

P = ActuatorParams.from_dict(models.load("lantto", "actuator"))
TABLE_C2 = models.load("lantto", "actuator")["table_C2"]


def test_linear_mode_is_eq3():
    """First-order current loop with time constant L/k_cf = 0.21 ms and F = c0 p + h_f0 i_c."""
    a = Actuator(P, linear=True)
    h = 1e-5
    t = np.arange(1, 101) * h
    out = []
    for _ in t:
        a.step(h, np.array([1.0, 0, 0, 0]), np.zeros(4), np.zeros(4))
        out.append(a.force(np.array([0.0, 1e-5, 0, 0])))
    out = np.array(out)
    expected = 280.0 * (1 - np.exp(-t * 200.0 / 0.042))
    np.testing.assert_allclose(out[:, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(out[:, 1], 2.3e6 * 1e-5, rtol=1e-12)  # position stiffness c0


def test_nonlinear_linearization_in_table_c2():
    a = Actuator(P, linear=False)
    h_f, c = a.linearization()
    assert TABLE_C2["h_f"][0] <= h_f <= TABLE_C2["h_f"][1]
    assert TABLE_C2["c"][0] <= c <= TABLE_C2["c"][1]
    # and near the zero-load values quoted in Sec 4.2 (340 N/A, 1.8e6 N/m)
    assert h_f == pytest.approx(340.0, rel=0.05)
    assert c == pytest.approx(1.8e6, rel=0.05)


def test_static_load_capacity_in_table_c2():
    a = Actuator(P, linear=False)
    F, _ = a.coil_force(P.i_max, a.s0)  # one magnet at i_max, nominal gap
    lo, hi = TABLE_C2["load_capacity"]
    assert lo <= F <= hi


def test_currents_and_voltages_stay_within_limits():
    a = Actuator(P, linear=False)
    a.set_steady(np.zeros(4))
    rng = np.random.default_rng(1)
    i_ref = np.zeros(4)
    for k in range(3000):
        if k % 50 == 0:
            i_ref = rng.uniform(-12, 12, 4)
        a.step(1e-4 if k % 3 else 1e-5, i_ref, rng.uniform(-2e-4, 2e-4, 4), rng.uniform(-0.05, 0.05, 4))
        assert all(0.0 <= i <= P.i_max for i in a.i_coil)
        assert all(abs(v) <= P.V_max for v in a.V_coil)


def test_voltage_saturated_slew_is_exact():
    """From bias to a large reference the UP coil rises at the voltage limit, L di/dt = V_max - r i
    (constant inductance: the closed-form integration is exact)."""
    a = Actuator(dataclasses.replace(P, variable_inductance=False), linear=False)
    a.set_steady(np.zeros(4))
    i0 = a.i_coil[0]
    h = 5e-4  # one long step, mostly saturated
    a.step(h, np.array([7.0, 0, 0, 0]), np.zeros(4), np.zeros(4))
    # saturated all step long? exit point is ref - V_max/k_cf = 9.75 - 0.75 = 9 A
    i_inf = P.V_max / P.r
    t_exit = -(P.L / P.r) * math.log((9.0 - i_inf) / (i0 - i_inf))
    assert t_exit > h
    assert a.i_coil[0] == pytest.approx(i_inf + (i0 - i_inf) * math.exp(-h * P.r / P.L), rel=1e-12)
    assert a.sat[0] == 1.0
    # DOWN coil (reference clipped to 0) discharges at -V_max and then decays
    assert a.i_coil[4] < i0


def test_step_size_independence_of_saturating_coils():
    """The closed-form exit from voltage saturation makes one 1 ms step match 100 steps of 10 us."""
    Pc = dataclasses.replace(P, variable_inductance=False)
    a, b = Actuator(Pc), Actuator(Pc)
    a.set_steady(np.zeros(4))
    b.set_steady(np.zeros(4))
    ref = np.array([6.0, -3.0, 0.5, 0.0])
    a.step(1e-3, ref, np.zeros(4), np.zeros(4))
    for _ in range(100):
        b.step(1e-5, ref, np.zeros(4), np.zeros(4))
    np.testing.assert_allclose(a.i_coil, b.i_coil, rtol=1e-9)


def test_force_bandwidth_eq4():
    """Table C2: 177 Hz with the current-dependent inductance; about 165 Hz with a constant 42 mH."""
    assert Actuator(P).force_bandwidth() == pytest.approx(177.0, rel=0.05)
    assert Actuator(dataclasses.replace(P, variable_inductance=False)).force_bandwidth() == pytest.approx(
        165.0, rel=0.01
    )


def test_dynamic_inductance_falls_with_current_fig6():
    a = Actuator(P)
    assert a.inductance(0.0) == P.L and a.inductance(P.i_bias) == pytest.approx(P.L, rel=0.01)
    L69 = a.inductance(6.9)
    assert 0.015 < L69 < 0.045 and L69 < a.inductance(5.0) < a.inductance(2.75)  # Fig 6 range


def test_variable_inductance_converges_with_the_step():
    """Mid-current inductance per step: 100 us steps agree with 1 us steps to well under 1 %."""
    ref = np.array([6.0, -3.0, 0.5, 0.0])
    out = []
    for h, n in ((1e-4, 10), (1e-6, 1000)):
        a = Actuator(P)
        a.set_steady(np.zeros(4))
        for _ in range(n):
            a.step(h, ref, np.zeros(4), np.zeros(4))
        out.append(np.array(a.i_coil))
    np.testing.assert_allclose(out[0], out[1], rtol=5e-3)
    # the slew at the voltage limit is faster at high current, where the inductance is lower
    a = Actuator(P)
    a.set_steady(np.zeros(4))
    i = [a.i_coil[0]]
    for _ in range(200):
        a.step(1e-5, np.array([7.25, 0, 0, 0]), np.zeros(4), np.zeros(4))
        i.append(a.i_coil[0])
    i = np.array(i)
    slope = np.diff(i) / 1e-5
    k3, k8 = np.searchsorted(i, 3.0), np.searchsorted(i, 8.0)
    for k in (k3, k8):  # over one step: L di/dt = V_max - r i at the mid-current
        im = 0.5 * (i[k] + i[k + 1])
        assert slope[k] == pytest.approx((P.V_max - P.r * im) / a.inductance(im), rel=0.02)
    assert slope[k8] > 2 * slope[k3]
