"""Rotor component: free-free modes, gyroscopic split, exact stepping, levitated statics."""

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.rotor import Rotor, RotorModel

HZ = 2 * np.pi


@pytest.fixture(scope="module")
def model():
    return RotorModel.from_dict(models.load("lantto", "rotor"))


def test_free_free_bending_modes(model):
    f = model.free_free_frequencies(0.0)
    # each bending mode appears once per plane
    assert f[0] == pytest.approx(652.0, abs=1.0) and f[1] == pytest.approx(652.0, abs=1.0)
    assert f[2] == pytest.approx(1190.0, abs=1.5) and f[3] == pytest.approx(1190.0, abs=1.5)


def test_forward_backward_split_at_540_hz(model):
    f = model.free_free_frequencies(540 * HZ)
    near = f[(f > 550) & (f < 750)]
    assert near.size == 2
    back, fwd = near
    # Sec 3.2: at full speed forward/backward about 5 % above/below the nonrotating 652 Hz
    assert 0.02 < (652.3 - back) / 652.3 < 0.07
    assert 0.02 < (fwd - 652.3) / 652.3 < 0.07


def test_unsupported_critical_speed_eq11(model):
    # Eq 11 with the modal matrices: K v = W^2 (M - G) v, first positive solution ~ 685 Hz (FEM value)
    f = model.unsupported_critical_speeds()
    assert f[0] == pytest.approx(685.0, rel=0.03)


def test_discretization_is_exact(model):
    """One step of h equals ten steps of h/10 under held forces (exact ZOH), also spinning."""
    F = np.array([120.0, -40.0, 30.0, 10.0])
    for omega in (0.0, 540 * HZ):
        a = Rotor(model, omega=omega, unbalance=np.array([1e-4, 0, 2e-4j]))
        b = Rotor(model, omega=omega, unbalance=np.array([1e-4, 0, 2e-4j]))
        a.step(1e-4, F)
        for _ in range(10):
            b.step(1e-5, F)
        np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-18)
        assert a.beta == pytest.approx(b.beta)


def test_free_rotor_translates_under_a_constant_force(model):
    r = Rotor(model, gravity=(0.0, 0.0))
    F = np.array([50.0, 50.0, 0.0, 0.0])  # pure translation load, 100 N total in x
    T = 0.01
    for _ in range(100):
        r.step(T / 100, F)
    # rigid modes are free: q = Q t^2 / (2 m) exactly (ZOH of a constant force)
    assert r.x[0] == pytest.approx(0.5 * 100.0 / 79.6 * T**2, rel=1e-9)
    assert r.x[1] == pytest.approx(0.5 * (0.344 - 0.365) * 50.0 / 4.75 * T**2, rel=1e-9)


def test_levitated_equilibrium_balances_gravity(model):
    r = Rotor(model, gravity=(0.0, -9.81))
    F = r.set_levitated()
    assert np.sum(F[2:]) == pytest.approx(79.6 * 9.81, rel=1e-9)  # bearings carry the weight
    np.testing.assert_allclose(F[:2], 0.0, atol=1e-9)
    np.testing.assert_allclose(r.outputs()[:4], 0.0, atol=1e-12)  # sensors at zero (< 1 pm)
    x0 = r.x.copy()
    for _ in range(100):
        r.step(1e-4, F)
    np.testing.assert_allclose(r.x, x0, rtol=1e-6, atol=1e-10)  # and it stays there
