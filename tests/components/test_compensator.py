"""Unbalance compensator (Sec 4.2-4.3): synchronous detection, schedule, and convergence vs theory."""

import math

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.loop import LinearLoop
from amb_cosim.components.compensator import CompensatorParams, UnbalanceCompensator
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.rotor import RotorModel
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, cli

P = CompensatorParams.from_dict(models.load("lantto", "compensator"))


def test_schedule_sec_4_3():
    assert P.k_unb(30.0) == 0
    assert P.k_unb(60.0) == pytest.approx(0.2 * np.exp(-1j * np.pi / 2))
    assert P.k_unb(150.0) == pytest.approx(0.2 * np.exp(-1j * np.pi / 3))
    assert P.k_unb(380.0) == pytest.approx(0.2)


def test_synchronous_detection_measures_the_phasor():
    """y = Re(Y e^{j gamma}) at 380 Hz: after the Eq 38 filter settles, y_S = Y (the factor 2)."""
    Ts, f = 2e-5, 380.0
    c = UnbalanceCompensator(P, Ts, enabled=False)
    Y = np.array([10e-6 * np.exp(0.3j), -5e-6j, 2e-6, 7e-6 * np.exp(-2j)])
    for k in range(int(0.4 / Ts)):
        g = 2 * math.pi * f * k * Ts
        c.update((Y * np.exp(1j * g)).real, g, f)
    np.testing.assert_allclose(c.y_S, Y, atol=0.01 * np.abs(Y).max())
    # and the compensation it would add cancels that phasor in yc
    c.u_S = -Y
    np.testing.assert_allclose(c.output((Y * np.exp(1j * 0.7)).real, 0.7), 0.0, atol=1e-18)


def _sync_norm(c):
    return np.sqrt(sum(c[f"yS_re_{k}"] ** 2 + c[f"yS_im_{k}"] ** 2 for k in ("1x", "2x", "1y", "2y")))


@pytest.mark.slow
def test_convergence_matches_eq42_43(tmp_path, fmu_dir):
    """Linear loop at 380 Hz: |y_S| shrinks per update by the spectral radius of I - k (I + L)^-1."""
    text = (LANTTO / "fig45.toml").read_text().replace("linear = false", "linear = true")
    text = text.replace('system = "system_unbalance.ssd"', f'system = "{(LANTTO / "system_unbalance.ssd").as_posix()}"')
    run = tmp_path / "lin.toml"
    run.write_text(text.replace("stop_time = 1.5", "stop_time = 1.3"))
    out = tmp_path / "lin.mcap"
    r = cli("run", str(run), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    c = read_signals(out)["/compensator"]
    yS = _sync_norm(c)
    before = np.array([yS[np.where(c["updates"] == n)[0][0] - 1] for n in range(1, 10)])
    observed = before[-1] / before[-2]
    loop = LinearLoop(
        RotorModel.from_dict(models.load("lantto", "rotor")),
        ActuatorParams.from_dict(models.load("lantto", "actuator")),
        ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]),
    )
    W = 2 * np.pi * 380.0
    S = np.linalg.inv(np.eye(4) + loop.open_loop(W, np.array([W]), "output")[0])
    rho = np.abs(np.linalg.eigvals(np.eye(4) - P.k_unb(380.0) * S)).max()
    assert observed == pytest.approx(rho, rel=0.10)
    assert np.all(np.diff(before) < 0)  # steadily diminishing (decrement < 1)


@pytest.mark.slow
def test_fig45_compensation_removes_the_synchronous_control_current(tmp_path, fmu_dir):
    out = tmp_path / "fig45.mcap"
    r = cli("run", str(LANTTO / "fig45.toml"), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    s = read_signals(out)
    ctl, t = s["/controller"], s["/controller"]["t"]
    before = np.abs(ctl["i_ref_2x"][(t > 0.2) & (t < 0.3)]).max()
    after = np.abs(ctl["i_ref_2x"][t > 1.4]).max()
    assert before > 1.0 and after < before / 5
    assert s["/compensator"]["updates"][-1] >= 11


@pytest.mark.slow
def test_balance_refuses_a_constant_speed_recording(run_file, tmp_path, fmu_dir):
    """One speed cannot separate three balancing planes: a clear error (it gave 1e11 g mm)."""
    run = run_file("""stop_time = 0.5
step = 2e-5
start = "levitated"
[parameters.rotor]
Omega = 2387.610416728243
unbalance_1 = 8e-4
[parameters.actuator]
linear = true
[parameters.controller]
Ts = 2e-5
[log]
variables = { rotor = ["y_*", "beta"] }
""")
    out = tmp_path / "const.mcap"
    assert cli("run", str(run), "-o", str(out), "-q").returncode == 0
    r = cli("balance", str(out), "--machine", str(LANTTO), "--from", "370", "--to", "390")
    assert r.returncode == 2 and "do not separate 3 balancing planes" in r.stderr and "Traceback" not in r.stderr, (
        r.stderr
    )
