"""Linear mode end to end: the three FMUs co-simulated against python-control's answer."""
import numpy as np
import pytest

from conftest import simulate
from loop_reference import pulse_response

HZ = 2 * np.pi


def cosim(run_file, fmu_dir, omega=0.0, gain=1.0, stop=0.1, every=1, amplitude=2500.0):
    p = run_file(f"""
start_time = 0.0
stop_time = {stop}
step = 1e-5
start = "rest"
[parameters.rotor]
g = 0.0
Omega = {omega}
[parameters.actuator]
linear = true
[parameters.controller]
gain = {gain}
Ts = 1e-5
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.0
amplitude = {amplitude}
duration = 1e-3
[log]
every = {every}
variables = {{ rotor = ["y_*"] }}
""")
    return simulate(p, fmu_dir)


@pytest.mark.parametrize("speed_hz", [0.0, 540.0])
def test_impulse_response_matches_python_control(run_file, fmu_dir, speed_hz):
    res, rec = cosim(run_file, fmu_dir, omega=speed_hz * HZ)
    assert res.status == "ok"
    t, yref = pulse_response(speed_hz * HZ, 2500.0, 1e-3, 1e-5, 0.1)
    assert np.allclose(rec.t, t)
    peak = np.max(np.abs(yref[0]))
    assert peak > 50e-6                       # a real transient, tens of micrometres
    for k, ch in enumerate(["y_1x", "y_2x", "y_1y", "y_2y"]):
        err = np.max(np.abs(rec["rotor"][ch] - yref[k]))
        assert err < 0.01 * peak, f"{ch}: max deviation {err:.3g} m vs 1 % of peak {peak:.3g} m"
    if speed_hz:
        # the gyroscopic coupling really is there: the y channels move at speed
        assert np.max(np.abs(rec["rotor"]["y_1y"])) > 0.01 * peak


def envelope(rec, t0, t1):
    y = rec["rotor"]["y_1x"]
    m = (rec.t >= t0) & (rec.t < t1)
    return np.max(np.abs(y[m]))


@pytest.mark.slow
@pytest.mark.parametrize("gain,stable", [(0.45, True), (2.5, True), (0.30, False), (3.4, False)])
def test_gain_margins_in_cosimulation(run_file, fmu_dir, gain, stable):
    """Seed: Eq 34 tolerates a common gain factor of about 0.38 ... 2.6 (Sec 3.4, Fig 30)."""
    res, rec = cosim(run_file, fmu_dir, gain=gain, stop=0.6, every=10, amplitude=500.0)
    if stable:
        assert res.status == "ok"
        first, last = envelope(rec, 0.0, 0.1), envelope(rec, 0.5, 0.6)
        assert last < 0.1 * first, f"gain {gain}: not decaying ({first:.3g} -> {last:.3g} m)"
    else:
        grew = res.status == "diverged" or envelope(rec, 0.5, 0.6) > 10 * envelope(rec, 0.0, 0.1)
        assert grew, f"gain {gain}: expected divergence"


@pytest.mark.slow
def test_analysis_gain_limit_holds_in_cosimulation(run_file, fmu_dir):
    """Two worlds, one model: just inside the analysed upper gain limit the co-simulation decays,
    just outside it diverges."""
    from amb_cosim import models
    from amb_cosim.components.actuator import ActuatorParams
    from amb_cosim.components.analysis.loop import LinearLoop
    from amb_cosim.components.analysis.margins import gain_range
    from amb_cosim.components.controllers.position import ControllerDesign
    from amb_cosim.components.rotor import RotorModel
    loop = LinearLoop(RotorModel.from_dict(models.load("lantto", "rotor")),
                      ActuatorParams.from_dict(models.load("lantto", "actuator")),
                      ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]))
    _, hi = gain_range(loop, 0.0)
    res_in, rec_in = cosim(run_file, fmu_dir, gain=0.9 * hi, stop=0.6, every=10, amplitude=500.0)
    res_out, rec_out = cosim(run_file, fmu_dir, gain=1.1 * hi, stop=0.6, every=10, amplitude=500.0)
    assert res_in.status == "ok" and envelope(rec_in, 0.5, 0.6) < envelope(rec_in, 0.0, 0.1)
    assert res_out.status == "diverged" or envelope(rec_out, 0.5, 0.6) > 10 * envelope(rec_out, 0.0, 0.1)
