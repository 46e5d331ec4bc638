"""Run events through the real FMUs: ramps and steps of inputs, parameter changes, failures."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from amb_cosim.orchestrator.engine.readback.readback import info

from conftest import cli, simulate

HZ = 2 * np.pi


def run(run_file, fmu_dir, body):
    return simulate(run_file(body), fmu_dir)


def test_speed_ramp_and_step(run_file, fmu_dir):
    """Omega ramps 0 -> 100 Hz over 20 ms, then steps to 50 Hz; beta integrates the held speed."""
    res, rec = run(
        run_file,
        fmu_dir,
        """
stop_time = 0.03
step = 1e-5
[parameters.actuator]
linear = true
[[events]]
kind = "ramp"
target = "rotor.Omega"
time = 0.0
value = 628.3185307179587
duration = 0.02
[[events]]
kind = "step"
target = "rotor.Omega"
time = 0.025
value = 314.1592653589793
[log]
variables = { rotor = ["beta"] }
""",
    )
    assert res.status == "ok"
    h = 1e-5
    t = rec.t
    omega = np.where(t < 0.02, 628.3185307179587 * t / 0.02, 628.3185307179587)
    omega = np.where(t >= 0.025 - h / 1000, 314.1592653589793, omega)
    beta = np.concatenate([[0.0], np.cumsum(omega[:-1] * h)])  # ZOH of the sampled speed
    np.testing.assert_allclose(rec["rotor"]["beta"], beta, rtol=1e-9, atol=1e-12)


def test_parameter_change_takes_effect(run_file, fmu_dir):
    """V_max drops from 150 V to 20 V at 5 ms: a reference step at 6 ms then slews at 20 V."""
    res, rec = run(
        run_file,
        fmu_dir,
        """
stop_time = 0.009
step = 1e-5
start = "levitated"
[[events]]
kind = "parameter"
target = "actuator.V_max"
time = 0.005
value = 20.0
[[events]]
kind = "step"
target = "actuator.i_ref_1x"
time = 0.006
value = 3.0
[log]
variables = { actuator = ["V_up_1x", "i_up_1x"] }
""",
    )
    assert res.status == "ok", res.message
    V, i = rec["actuator"]["V_up_1x"], rec["actuator"]["i_up_1x"]
    before, after = rec.t < 0.005, rec.t > 0.0061
    assert np.all(np.abs(V[before]) < 20.0)  # at rest the voltage is small
    assert np.max(np.abs(V[after])) <= 20.0 + 1e-9 and np.max(V[after]) == pytest.approx(20.0)
    # slewing at the 20 V limit: di/dt = (20 V - r i)/L ~ 430 A/s, far from the 150 V slope
    k = np.searchsorted(rec.t, 0.0062)
    slope = (i[k + 10] - i[k]) / (rec.t[k + 10] - rec.t[k])
    assert slope == pytest.approx((20.0 - i[k]) / 0.042, rel=0.05)


def test_failing_run_still_finishes_its_recording(tmp_path, run_file, fmu_dir):
    """The controller refuses a step that is not a multiple of Ts: exit 2, file complete."""
    p = run_file("""
stop_time = 0.001
step = 1e-5
[parameters.controller]
Ts = 3e-5
""")
    out = tmp_path / "fail.mcap"
    r = cli("run", str(p), "-o", str(out))
    assert r.returncode == 3 and "Traceback" not in r.stderr  # exit 3: an FMU failed
    assert "controller" in r.stderr and "fmi2DoStep failed" in r.stderr
    d = info(out)  # summary section present: the file was finished
    assert d["status"] == "error"
    with open(out, "rb") as f:
        logs = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(topics=["/events"])]
    assert any(e["level"] == 4 and "fmi2DoStep" in e["message"] for e in logs)


def test_multirate_controller_holds_its_output(run_file, fmu_dir):
    """Controller at 10x the macro step (Ts = 100 us): output held between its samples."""
    res, rec = run(
        run_file,
        fmu_dir,
        """
stop_time = 0.05
step = 1e-5
[steps]
controller = 10
[parameters.rotor]
g = 0.0
[parameters.actuator]
linear = true
[parameters.controller]
Ts = 1e-4
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.001
amplitude = 500.0
duration = 1e-3
[log]
variables = { controller = ["i_ref_1x"], rotor = ["y_1x"] }
""",
    )
    assert res.status == "ok"
    u = rec["controller"]["i_ref_1x"]
    blocks = u[: (u.size // 10) * 10].reshape(-1, 10)
    assert np.all(blocks == blocks[:, :1])  # constant within each sample period
    assert np.count_nonzero(np.diff(blocks[:, 0])) > 100  # and it does change between samples
    y = rec["rotor"]["y_1x"]
    assert np.max(np.abs(y[rec.t > 0.04])) < 0.1 * np.max(np.abs(y))  # still a stable loop
