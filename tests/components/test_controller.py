"""Controller component against Lantto's (1999) transfer functions typed independently here."""

import control
import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.controllers.position import ControllerDesign, PositionController, rotation

from loop_reference import W, biq, lp2, s

# Eq 34 as printed in Lantto (1999)
C1 = lp2(350, 0.2) * (25000 * (1 + 1 / (0.15 * s)) + 55 * s / (0.00035 * s + 1)) * biq(700, 0.15, 600, 0.15)
C2 = lp2(600, 0.25) * (22000 * (1 + 1 / (0.15 * s)) + 37 * s / (0.0001 * s + 1)) * biq(700, 0.25, 800, 0.2)
# Eq 18
C18 = lp2(600, 0.4) * (25000 * (1 + 1 / (0.15 * s)) + 45 * s / (0.0001 * s + 1)) / (0.00021 * s + 1)

FREQS = np.array([1.0, 10.0, 68.0, 100.0, 250.0, 652.0, 1190.0])


def design(name):
    return ControllerDesign.from_dict(name, models.load("lantto", "controllers")[name])


def test_eq34_rotation_structure_matches_seed():
    d = design("eq34")
    G = d.frequency_response(W * FREQS)
    R1, R2 = rotation(-45.0), rotation(45.0)
    for k, f in enumerate(FREQS):
        ref = R2 @ np.diag([C1(1j * W * f), C2(1j * W * f)]) @ R1
        np.testing.assert_allclose(G[k, :2, :2], ref, rtol=1e-9)
        np.testing.assert_allclose(G[k, 2:, 2:], ref, rtol=1e-9)  # y plane equal to x plane
        np.testing.assert_allclose(G[k, :2, 2:], 0.0)  # no x-y coupling


def test_state_space_realization_matches_transfer_functions():
    d = design("eq34")
    sys = d.to_control()
    for f in FREQS:
        np.testing.assert_allclose(control.evalfr(sys, 1j * W * f), d.frequency_response([W * f])[0], rtol=1e-8)
    d18 = design("eq18")
    assert d18.amplifier_lag_tau == 0.00021  # the current loop's lag is the actuator's
    for f in FREQS:
        lag = 1 / (0.00021 * 1j * W * f + 1)
        np.testing.assert_allclose(d18.frequency_response([W * f])[0][0, 0] * lag, C18(1j * W * f), rtol=1e-9)


@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_discrete_controller_close_to_continuous_at_10us(method):
    d = design("eq34")
    c = PositionController(d, 1e-5, method)
    dsys = control.ss(c.Ad, c.Bd, c.Cd, c.Dd, 1e-5)
    for f in (10.0, 100.0, 300.0):
        Gd = control.evalfr(dsys, np.exp(1j * W * f * 1e-5))
        Gc = d.frequency_response([W * f])[0]
        assert np.max(np.abs(Gd - Gc)) < 0.01 * np.max(np.abs(Gc))


def test_negative_feedback_gain_and_rest_state():
    c = PositionController(design("eq34"), 1e-5, gain=2.0)
    y = np.array([1e-6, 0, 0, 0])
    u = c.output(y)
    assert u[0] < 0  # i_ref = -gain C y: pushes back
    c.set_steady(np.array([0.0, 0.0, 1.5, 1.2]))
    for _ in range(1000):
        c.update(np.zeros(4))
    np.testing.assert_allclose(c.output(np.zeros(4)), [0.0, 0.0, 1.5, 1.2], atol=1e-12)
