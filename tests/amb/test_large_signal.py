"""Amplifier saturation at large amplitude: analysis (Fig 32) and co-simulation (Fig 33)."""

import dataclasses

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.describing import relative_response, with_vmax
from amb_cosim.components.analysis.large_signal import limit_cycle_gains, limit_cycle_search, small_signal_limit
from amb_cosim.components.analysis.loop import LinearLoop
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.retainer import RetainerBearings
from amb_cosim.components.rotor import RotorModel
from amb_cosim.orchestrator.engine.readback.readback import read_events, read_signals

from conftest import LANTTO, cli

#: (on one worker: its tests share the Fig 33 runs)
pytestmark = pytest.mark.xdist_group("fig33")

P = ActuatorParams.from_dict(models.load("lantto", "actuator"))
LOOP = LinearLoop(
    RotorModel.from_dict(models.load("lantto", "rotor")),
    P,
    ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]),
)
FREQS = [50, 75, 100, 150, 200, 250, 300]
AMPS = [0.05, 1, 2, 3, 4, 5, 6, 8, 10, 15, 20]


def test_retainer_contact_law():
    r = RetainerBearings(clearance=250e-6, radius=0.03, stiffness=1e7, damping=0.0, friction=0.0)
    F, flags = r.contact([300e-6, 0, 0, 0], [0, 0, 0, 0], 0.0)
    assert flags == [1.0, 0.0]
    assert F[0] == pytest.approx(-1e7 * 50e-6) and F[1:] == [0.0, 0.0, 0.0]
    F, flags = RetainerBearings(clearance=250e-6, radius=0.03).contact([300e-6, 0, 0, 0], [0, 0, 0, 0], 0.0)
    assert flags == [1.0, 0.0] and F == [0.0] * 4  # off by default: reported, not simulated
    # friction opposes the surface speed: spinning +Omega, contact at +x -> force along -y
    F, _ = RetainerBearings(clearance=250e-6, radius=0.03, stiffness=1e7, friction=0.2).contact(
        [300e-6, 0, 0, 0], [0] * 4, 1000.0
    )
    assert F[2] == pytest.approx(-0.2 * 1e7 * 50e-6, rel=1e-6)


@pytest.mark.slow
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


def test_the_describing_function_tells_the_co_simulations_story():
    """At 75 V the Fig 33 co-simulations (below) recover from the large hammer at +50 % with the falling
    L(i) and go unstable with the constant 42 mH: the describing function of the same actuator, its
    minimum searched over a fine (a, w) grid, puts the limit-cycle gain above 1.5 for the one and below
    for the other. On Fig 9's few frequencies and amplitudes the minimum is missed (both above 2.5)."""
    from amb_cosim.orchestrator.amb.analysis.describe import SEARCH_AMPS, SEARCH_FREQS

    def k(params) -> float:
        return limit_cycle_search(params, LOOP, 75.0, SEARCH_FREQS, SEARCH_AMPS * P.i_max)["limit_cycle_gain"]

    falling, constant = k(P), k(dataclasses.replace(P, variable_inductance=False))
    assert 1.5 < falling < 2.2 and constant < 1.3, (falling, constant)
    coarse = limit_cycle_gains(
        LOOP, 0.0, FREQS, np.array([relative_response(with_vmax(P, 75.0), AMPS, f)[0] for f in FREQS])
    )
    assert coarse[np.isfinite(coarse)].min() > 1.3 * falling


@pytest.fixture(scope="module")
def fig33(tmp_path_factory, fmu_dir):
    """The shipped Fig 33 runs at 75 V, and the same at 150 V: {(size, V_max): (exit code, stdout, mcap)}."""
    out = {}
    d = tmp_path_factory.mktemp("fig33")
    for size in ("medium", "large"):
        for V in (75.0, 150.0):
            run = d / f"{size}_{V:g}.toml"
            run.write_text(
                (LANTTO / f"fig33_{size}.toml")
                .read_text()
                .replace("V_max = 75.0", f"V_max = {V}")
                .replace('system = "system.ssd"', f'system = "{(LANTTO / "system.ssd").as_posix()}"')
            )
            mcap = d / f"{size}_{V:g}.mcap"
            r = cli("run", str(run), "-o", str(mcap), "--native")
            out[size, V] = (r.returncode, r.stdout + r.stderr, mcap)
    return out


@pytest.mark.slow
def test_fig33_medium_recovers_large_goes_unstable_both_recover_at_150_v(fig33):
    """Sec 3.5 / Fig 33 at the thesis' +50 % gain (constant L_dyn0, the run files' stated choice):
    at 75 V the medium impulse recovers, the large one drives the rotor through the retainer onto
    the stator poles (retainer contact first, then the run's clean stop); at 150 V both recover."""
    for key in (("medium", 75.0), ("medium", 150.0), ("large", 150.0)):
        code, text, mcap = fig33[key]
        assert code == 0, (key, text)
        p = read_signals(mcap)["/rotor"]["p_1x"]
        t = read_signals(mcap)["/rotor"]["t"]
        assert np.abs(p[t > 0.17]).max() < 0.1 * np.abs(p).max(), key  # recovered
    code, text, mcap = fig33["large", 75.0]
    assert code == 1 and "(the rotor on the stator poles)" in text, text
    events = [e["message"] for e in read_events(mcap)]
    assert any("retainer bearing contact at rotor end 1" in e for e in events)
    assert np.max(read_signals(mcap)["/rotor"]["contact_1"]) == 1.0


@pytest.mark.slow
def test_the_falling_inductance_recovers_where_fig33_does_not(tmp_path, fmu_dir):
    """The documented conflict: with the default falling L(i) (Eq 4: 177 Hz, Table C2) the large
    impulse at 75 V and +50 % recovers; the constant 42 mH (Eq 4: 165 Hz) is what reproduces Fig 33."""
    from amb_cosim.components.actuator import Actuator

    run = tmp_path / "li.toml"
    run.write_text(
        (LANTTO / "fig33_large.toml")
        .read_text()
        .replace("variable_inductance = false", "variable_inductance = true")
        .replace('system = "system.ssd"', f'system = "{(LANTTO / "system.ssd").as_posix()}"')
    )
    r = cli("run", str(run), "-o", str(tmp_path / "li.mcap"), "--native")
    assert r.returncode == 0 and "status           ok" in r.stdout, r.stdout + r.stderr
    assert Actuator(P).force_bandwidth() == pytest.approx(176.8, abs=0.1)
    assert Actuator(dataclasses.replace(P, variable_inductance=False)).force_bandwidth() == pytest.approx(
        164.8, abs=0.1
    )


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
    """Sec 3.5: thresholds above 2, higher when only the 1-end is disturbed (Lantto 1999: 2.9 and
    3.8). (Run with the native FMUs, twins of the pythonfmu ones: tests/fmus/test_native_machine.py.)"""
    from amb_cosim.orchestrator.amb.runtime.threshold import staircase_threshold

    levels = [1.5 + 0.25 * k for k in range(15)]
    found = {}
    for name in ("fig35_both_x", "fig35_1end"):
        out = tmp_path / f"{name}.mcap"
        r = cli("run", str(LANTTO / f"{name}.toml"), "-o", str(out), "-q", "--native")
        assert r.returncode == 0, r.stderr
        rot = read_signals(out)["/rotor"]
        found[name] = staircase_threshold(
            rot["t"], {k: v for k, v in rot.items() if k.startswith("p_")}, 0.01, 0.15, levels
        )
    assert found["fig35_both_x"] is not None and found["fig35_both_x"] > 2.0
    assert found["fig35_1end"] is None or found["fig35_1end"] > found["fig35_both_x"]
