"""Amplifier saturation at large amplitude: analysis (Fig 32) and co-simulation (Fig 33)."""
import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.describing import relative_response, with_vmax
from amb_cosim.components.analysis.large_signal import limit_cycle_gains, small_signal_limit
from amb_cosim.components.analysis.loop import LinearLoop
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.retainer import RetainerBearings
from amb_cosim.components.rotor import RotorModel
from conftest import LANTTO, cli
from amb_cosim.orchestrator.engine.readback import read_events, read_signals

P = ActuatorParams.from_dict(models.load("lantto", "actuator"))
LOOP = LinearLoop(RotorModel.from_dict(models.load("lantto", "rotor")), P,
                  ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]))
FREQS = [50, 75, 100, 150, 200, 250, 300]
AMPS = [0.05, 1, 2, 3, 4, 5, 6, 8, 10, 15, 20]


def test_retainer_contact_law():
    r = RetainerBearings(clearance=250e-6, radius=0.03, stiffness=1e7, damping=0.0, friction=0.0)
    F, flags = r.contact([300e-6, 0, 0, 0], [0, 0, 0, 0], 0.0)
    assert flags == [1.0, 0.0]
    assert F[0] == pytest.approx(-1e7 * 50e-6) and F[1:] == [0.0, 0.0, 0.0]
    F, flags = RetainerBearings(clearance=250e-6, radius=0.03).contact([300e-6, 0, 0, 0], [0, 0, 0, 0], 0.0)
    assert flags == [1.0, 0.0] and F == [0.0] * 4          # off by default: reported, not simulated
    # friction opposes the surface speed: spinning +Omega, contact at +x -> force along -y
    F, _ = RetainerBearings(clearance=250e-6, radius=0.03, stiffness=1e7, friction=0.2).contact([300e-6, 0, 0, 0], [0] * 4, 1000.0)
    assert F[2] == pytest.approx(-0.2 * 1e7 * 50e-6, rel=1e-6)


def test_limit_cycle_prediction_fig32():
    """Sec 3.5: with 150 V the small-signal limit comes first; with 75 V a limit cycle is possible
    at a lower gain than small-signal instability."""
    k_ss = small_signal_limit(LOOP, 0.0, list(np.linspace(50, 300, 51)))
    k = {}
    for V in (150.0, 75.0):
        g = np.array([relative_response(with_vmax(P, V), AMPS, f)[0] for f in FREQS])
        kk = limit_cycle_gains(LOOP, 0.0, FREQS, g)
        k[V] = np.min(kk[np.isfinite(kk)])
    assert k[150.0] >= 0.99 * k_ss
    assert k[75.0] < 0.95 * k_ss




@pytest.fixture(scope="module")
def fig33(tmp_path_factory, fmu_dir):
    out = {}
    d = tmp_path_factory.mktemp("fig33")
    for size in ("medium", "large"):
        mcap = d / f"{size}.mcap"
        r = cli("run", str(LANTTO / f"fig33_{size}.toml"), "-o", str(mcap))
        assert r.returncode == 0, r.stderr
        out[size] = mcap
    return out


@pytest.mark.slow
def test_fig33_medium_recovers_large_limit_cycles(fig33):
    m, l = read_signals(fig33["medium"])["/rotor"], read_signals(fig33["large"])["/rotor"]
    late_m = np.abs(m["p_1x"][m["t"] > 0.17]).max()
    late_l = np.abs(l["p_1x"][l["t"] > 0.17]).max()
    assert late_m < 0.1 * np.abs(m["p_1x"]).max()            # medium impulse: recovers
    assert late_l > 100e-6                                    # large one: sustained oscillation
    assert np.max(l["contact_1"]) == 1.0 and np.max(m["contact_1"]) == 0.0
    events = [e["message"] for e in read_events(fig33["large"])]
    assert any("retainer bearing contact at rotor end 1" in e for e in events)


@pytest.mark.slow
@pytest.mark.parametrize("gain", [1.0, 2.4])
def test_no_limit_cycle_at_150_v(run_file, fmu_dir, gain):
    """Sec 3.5: at 150 V the large hammer recovers at every gain inside the small-signal range."""
    from conftest import simulate
    p = run_file(f"""
stop_time = 0.15
step = 1e-5
start = "levitated"
[parameters.actuator]
linear = false
V_max = 150.0
[parameters.controller]
gain = {gain}
[parameters.rotor]
retainer_stiffness = 5e7
retainer_damping = 2000.0
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.01
amplitude = 5000.0
duration = 1e-3
[log]
every = 10
variables = {{ rotor = ["p_1x"] }}
""")
    res, rec = simulate(p, fmu_dir)
    assert res.status == "ok"
    y = rec["rotor"]["p_1x"]
    assert np.abs(y[rec.t > 0.12]).max() < 0.05 * np.abs(y).max()


@pytest.mark.slow
def test_fig35_saturation_thresholds(tmp_path, fmu_dir):
    """Sec 3.5: thresholds above 2, higher when only the 1-end is disturbed (seed: 2.9 and 3.8)."""
    from amb_cosim.orchestrator.amb.threshold import staircase_threshold
    levels = [1.5 + 0.25 * k for k in range(15)]
    found = {}
    for name in ("fig35_both_x", "fig35_1end"):
        out = tmp_path / f"{name}.mcap"
        r = cli("run", str(LANTTO / f"{name}.toml"), "-o", str(out), "-q")
        assert r.returncode == 0, r.stderr
        rot = read_signals(out)["/rotor"]
        found[name] = staircase_threshold(rot["t"], {k: v for k, v in rot.items() if k.startswith("p_")},
                                          0.01, 0.15, levels)
    assert found["fig35_both_x"] is not None and found["fig35_both_x"] > 2.0
    assert found["fig35_1end"] is None or found["fig35_1end"] > found["fig35_both_x"]
