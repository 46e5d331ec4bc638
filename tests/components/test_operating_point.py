"""The actuator linearized per channel at an operating point (Actuator.channel_linearization) and
the linear loop built on it (LinearLoop.operating_point), against independent paths: the
actuator's own static force by differences, the nominal loop, the zero-load linearization."""

import dataclasses

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import Actuator, ActuatorParams
from amb_cosim.components.analysis.loop import LinearLoop, OperatingPoint
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.equilibrium import levitated_references
from amb_cosim.components.rotor import RotorModel

ROTOR = RotorModel.from_dict(models.load("lantto", "rotor"))
ACT = ActuatorParams.from_dict(models.load("lantto", "actuator"))
EQ34 = ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"])


@pytest.fixture(scope="module")
def levitated():
    a = Actuator(ACT)
    q, _, i_ref = levitated_references(ROTOR, (0.0, -9.81), 0.0, a)
    pos = ROTOR.output_matrices()["p"][:, : 2 * ROTOR.n] @ q
    return a, i_ref, pos


def test_each_channel_is_the_static_force_differentiated(levitated):
    """h_f = dF/di_ref and c = dF/dp of the actuator's steady force at the levitated references
    (static_force: the steady coil currents, both magnets), channel by channel."""
    a, i_ref, pos = levitated
    h_f, c, _, _ = a.channel_linearization(i_ref, pos)
    for ch in range(4):
        e = np.eye(4)[ch]
        dh = (a.static_force(i_ref + 1e-5 * e, pos)[ch] - a.static_force(i_ref - 1e-5 * e, pos)[ch]) / 2e-5
        dc = (a.static_force(i_ref, pos + 1e-9 * e)[ch] - a.static_force(i_ref, pos - 1e-9 * e)[ch]) / 2e-9
        assert h_f[ch] == pytest.approx(dh, rel=1e-6) and c[ch] == pytest.approx(dc, rel=1e-4)
    assert h_f[0] == pytest.approx(h_f[1]) and h_f[2] != pytest.approx(h_f[0], rel=1e-3)  # the y axes carry the rotor
    assert c[2] > 1.1 * c[0]


def test_the_motion_voltage_term_is_the_stepped_actuators_response_to_a_moving_rotor(levitated):
    """The position-to-force response of the nonlinear actuator stepped in time (its own coil
    equations, motion voltage included; references held, a small sine of the rotor position on
    one channel) is c - sum over the coils of g jw / (jw + k_c), on a loaded and an unloaded
    channel, at 50 Hz (the damping) and 1 kHz (the stiffness the flux adds)."""
    a0, i_ref, pos = levitated
    _, c, _, motion = a0.channel_linearization(i_ref, pos)
    amp = 1e-8
    for ch, f in ((0, 50.0), (3, 50.0), (0, 1000.0)):
        a = Actuator(ACT)
        a.i_coil = list(a.steady_currents(i_ref))
        w = 2 * np.pi * f
        n_per = 4000  # steps per period: the motion voltage is taken at each step's start
        h = 1 / f / n_per
        acc, F0 = 0.0j, None
        for n in range(6 * n_per):
            t = n * h
            p, v = pos.copy(), np.zeros(4)
            p[ch] += amp * np.sin(w * t)
            v[ch] = amp * w * np.cos(w * t)
            F = a.force(p, v)[ch]
            F0 = F if F0 is None else F0
            if n >= 4 * n_per:  # two whole periods after settling
                acc += (F - F0) * np.exp(-1j * w * t)
            a.step(h, i_ref, p, v)
        measured = acc / n_per / (amp / 1j)  # phasors 2 mean(x e^-jwt): F over p = amp sin(wt)
        predicted = c[ch] - sum(g * 1j * w / (1j * w + kc) for g, kc in motion[ch])
        assert abs(measured / predicted - 1) < 2e-3, (ch, f, measured, predicted)
        assert abs(predicted / c[ch] - 1) > 0.01  # the motion voltage matters at this frequency


def test_at_zero_load_it_is_the_zero_load_linearization():
    a = Actuator(ACT)
    h_f, c, k, _ = a.channel_linearization(np.zeros(4), np.zeros(4))
    h0, c0 = a.linearization()
    np.testing.assert_allclose(h_f, h0, rtol=1e-6)
    np.testing.assert_allclose(c, c0, rtol=1e-4)
    i_coil = ACT.k_cf * ACT.i_bias / (ACT.k_cf + ACT.r)  # the coils' steady current at zero load
    np.testing.assert_allclose(k, (ACT.k_cf + ACT.r) / a.inductance(i_coil), rtol=1e-12)


def test_an_operating_point_of_the_nominal_constants_is_the_nominal_loop():
    nominal = LinearLoop(ROTOR, ACT, EQ34)
    same = dataclasses.replace(
        nominal, operating_point=OperatingPoint((ACT.h_f0,) * 4, (ACT.c0,) * 4, (ACT.k_cf / ACT.L,) * 4)
    )
    w = 2 * np.pi * np.geomspace(1.0, 2000.0, 50)
    for om in (0.0, 2 * np.pi * 540):
        np.testing.assert_allclose(np.sort_complex(same.poles(om)), np.sort_complex(nominal.poles(om)), rtol=1e-9)
        np.testing.assert_allclose(same.open_loop(om, w), nominal.open_loop(om, w), rtol=1e-12)


def test_the_operating_point_moves_the_loaded_axis_only(levitated):
    """Per-channel constants enter the plant (position stiffness) and the actuator (h_f, k) of
    their channel: with the x channels at the nominal constants the x block of the open loop at
    rest is the nominal one, the y block is not."""
    a, i_ref, pos = levitated
    h_f, c, k, _ = a.channel_linearization(i_ref, pos)
    nominal = LinearLoop(ROTOR, ACT, EQ34)
    op = OperatingPoint(
        (ACT.h_f0, ACT.h_f0, h_f[2], h_f[3]), (ACT.c0, ACT.c0, c[2], c[3]), (ACT.k_cf / ACT.L,) * 2 + (k[2], k[3])
    )
    moved = dataclasses.replace(nominal, operating_point=op)
    w = 2 * np.pi * np.geomspace(1.0, 2000.0, 40)
    L0, L1 = nominal.open_loop(0.0, w), moved.open_loop(0.0, w)
    np.testing.assert_allclose(L1[:, :2, :2], L0[:, :2, :2], rtol=1e-10)
    assert np.max(np.abs(L1[:, 2:, 2:] - L0[:, 2:, 2:])) > 0.05 * np.max(np.abs(L0[:, 2:, 2:]))
    # the state-space closed loop agrees with the frequency responses (one model)
    G = moved.actuator_response(w)
    ss = moved.actuator_ss()
    import control

    np.testing.assert_allclose(np.stack([np.diag(control.evalfr(ss, 1j * x)) for x in w]), G, rtol=1e-9)


def test_analyze_at_the_operating_point_through_the_installed_cli(tmp_path):
    """The shipped hammer (nonlinear actuator, gravity along -y): the loop linearized per channel
    is printed and written, the loaded y channels with their own constants; every figure is drawn."""
    import json

    from conftest import LANTTO, cli

    r = cli(
        "analyze",
        str(LANTTO / "hammer.toml"),
        "--at",
        "operating-point",
        "--speeds",
        "0",
        "-o",
        str(tmp_path / "a"),
        "--json",
        str(tmp_path / "a.json"),
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "actuator at the operating point" in r.stdout
    op = json.loads((tmp_path / "a.json").read_text())["description"]["operating_point"]
    assert op["h_f"][0] == pytest.approx(op["h_f"][1]) and op["c"][2] > 1.1 * op["c"][0]
    assert (tmp_path / "a" / "campbell.png").stat().st_size > 10_000
