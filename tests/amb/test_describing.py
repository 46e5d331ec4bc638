"""Describing functions of the saturating actuator (Sec 2.2, Eq 7, Fig 9-10)."""

import json

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.describing import first_harmonic, relative_response, step_grid, with_vmax

from conftest import cli, simulate
from systems import inside

P = ActuatorParams.from_dict(models.load("lantto", "actuator"))


@pytest.mark.parametrize("f", [50.0, 150.0, 300.0])
def test_small_signal_response_equals_the_linearization(f):
    """At small amplitude the simulated first harmonic is the analytic small-signal response."""
    g_rel, _ = relative_response(P, [0.02, 0.05], f)
    np.testing.assert_allclose(g_rel, 1.0, atol=0.01)


def test_voltage_limit_drops_the_phase_more_at_75_v():
    """Fig 9: at 300 Hz and large amplitude the phase drop is larger with V_max = 75 V."""
    g150, _ = relative_response(P, [3.0], 300.0)
    g75, _ = relative_response(with_vmax(P, 75.0), [3.0], 300.0)
    ph150, ph75 = np.degrees(np.angle(g150[0])), np.degrees(np.angle(g75[0]))
    assert ph75 < ph150 - 10.0 < -10.0
    assert abs(g75[0]) < abs(g150[0]) < 1.0


def test_current_limit_drops_the_gain_without_phase_at_low_frequency():
    """Sec 2.2: at low frequency the current limit dominates: gain falls, phase stays (slight lead)."""
    g, _ = relative_response(P, [6.0, 10.0], 50.0)
    assert np.all(np.abs(g) < 0.9)
    assert np.all(np.abs(np.degrees(np.angle(g))) < 3.0)


def test_saturating_500hz_disturbance_adds_phase_lag():
    """Fig 10: a saturating 500 Hz disturbance (a_rel = 2) lags the small-signal response."""
    _, g0 = relative_response(P, [0.2], 75.0, a_rel=0.0)
    _, g2 = relative_response(P, [0.2], 75.0, a_rel=2.0)
    assert np.angle(g2[0]) < np.angle(g0[0]) - np.radians(5)


def test_actuator_fmu_gives_the_same_first_harmonic(tmp_path, fmu_dir):
    """Drive the actuator FMU alone through the orchestrator: same first harmonic as the component."""
    f, a = 150.0, 3.0
    h, n_settle, n_per = step_grid(f)
    spp = int(round(1 / f / h))
    n = (n_settle + n_per) * spp
    (tmp_path / "act.ssd").write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="act"><ssd:System name="act"><ssd:Elements>
  <ssd:Component name="actuator" source="{inside(fmu_dir / "AmbActuator.fmu", tmp_path, "ours").as_posix()}"/></ssd:Elements></ssd:System>
</ssd:SystemStructureDescription>""")
    run = tmp_path / "df.toml"
    run.write_text(f"""system = "act.ssd"
stop_time = {repr(n * h)}
step = {repr(h)}
[[events]]
kind = "sine"
target = "actuator.i_ref_1x"
time = 0.0
amplitude = {a}
frequency = {f}
phase_deg = 90.0
[log]
variables = {{ actuator = ["F_1x"] }}
""")
    res, rec = simulate(run, fmu_dir)
    assert res.status == "ok"
    t, F = rec.t[:n], rec["actuator"]["F_1x"][:n]
    k = np.arange(n) >= n_settle * spp
    g_fmu = 2.0 * np.sum(np.exp(-2j * np.pi * f * t[k]) * F[k]) / (n_per * spp) / a
    g_cmp = first_harmonic(P, [a], f, mid_step=False)[0]
    assert g_fmu == pytest.approx(g_cmp, rel=1e-6)


@pytest.mark.slow
def test_describe_cli(tmp_path):
    out = tmp_path / "de"
    r = cli("describe", "-o", str(out), "--csv", str(out / "g.csv"), "--json", str(out / "g.json"))
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "g.json").read_text())
    assert d["force_bandwidth_hz"] == pytest.approx(177.0, rel=0.05)
    assert 1300 <= d["static_load_capacity_n"] <= 1800
    assert set(d["g_rel"]) == {"150", "75"}
    ls = d["large_signal"]["vmax"]
    assert not ls["150"]["limit_cycle_before_small_signal_instability"]
    assert ls["75"]["limit_cycle_before_small_signal_instability"]
    rows = (out / "g.csv").read_text().splitlines()
    assert rows[0].startswith("V_max,frequency_hz") and len(rows) == 1 + 2 * 7 * 16
    for name in ("describing_fig9.png", "describing_fig10.png", "large_signal_fig32.png", "describing_inductance.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    # the two inductance models (Eq 4 against Fig 33): with a constant L_dyn0 Eq 4 is 2 V_max / (L0 i_fmax)
    ind = d["inductance"]
    assert ind["bandwidth_constant_hz"] == pytest.approx(2 * 150.0 / (0.042 * 6.9) / (2 * np.pi), rel=1e-12)
    assert ind["bandwidth_falling_hz"] == pytest.approx(d["force_bandwidth_hz"]) and ind["variable_inductance"]
    assert 2 * 150.0 / (ind["constant_for_falling_bandwidth_h"] * 6.9) / (2 * np.pi) == pytest.approx(
        ind["bandwidth_falling_hz"]
    )
    assert (
        "inductance models        Eq 4 with the falling L(i) 176.8 Hz, with a constant L_dyn0 = 42 mH 164.8 Hz"
        in r.stdout
    )
    assert cli("describe", "--vmax", "abc").returncode == 2


def test_eddy_current_lag_option():
    """Sec 2.1: a ~5 deg current-to-force lag (off by default) shows in the first harmonic."""
    import dataclasses

    lag = dataclasses.replace(P, eddy_lag_deg=5.0, eddy_lag_frequency=100.0)
    g, _ = relative_response(lag, [0.05], 100.0)
    assert np.degrees(np.angle(g[0])) == pytest.approx(-5.0, abs=0.2)
    assert abs(g[0]) == pytest.approx(np.cos(np.radians(5.0)), rel=0.01)


def test_xy_cross_coupling_option():
    import dataclasses

    from amb_cosim.components.actuator import Actuator

    a = Actuator(dataclasses.replace(P, xy_coupling=0.05))
    F = a.static_force(np.array([2.0, 0.0, 0.0, 0.0]), np.zeros(4)) - a.static_force(np.zeros(4), np.zeros(4))
    assert F[2] == pytest.approx(0.05 * F[0]) and F[1] == 0.0 and F[3] == 0.0


def _scalar_first_harmonic(params, amplitudes, f, a_rel):
    """Eq 7 the plain way: the Actuator component stepped one step at a time, four amplitudes
    on its four axes, the rotor held at the magnet centre (the reference of the coil bank)."""
    import math

    from amb_cosim.components.actuator import Actuator

    h, n_settle, n_per = step_grid(f)
    spp = int(round(1 / f / h))
    act = Actuator(params)
    act.set_steady(np.zeros(4))
    amps = np.zeros(4)
    amps[: len(amplitudes)] = amplitudes
    acc, zero = np.zeros(4, complex), [0.0] * 4
    w = 2 * math.pi * f
    for k in range((n_settle + n_per) * spp):
        t = k * h
        tm = t + 0.5 * h
        hf = a_rel * 1.37 * math.cos(2 * math.pi * 500.0 * tm)
        if k >= n_settle * spp:
            acc += np.exp(-1j * w * t) * act.force(zero)
        act.step(h, [a * math.cos(w * tm) + hf for a in amps], zero, zero)
    return (2.0 * acc / (n_per * spp) / amps)[: len(amplitudes)]


@pytest.mark.parametrize(
    ("change", "f", "a_rel"),
    [
        ({}, 50.0, 0.0),
        ({}, 300.0, 0.0),
        ({}, 75.0, 2.0),
        ({"V_max": 75.0}, 150.0, 0.0),
        ({"variable_inductance": False}, 100.0, 1.0),
        ({"eddy_lag_deg": 5.0}, 100.0, 0.0),
        ({"force_factor": (1.2, 1.2, 1.2, 1.2)}, 200.0, 0.0),
    ],
)
def test_coil_bank_equals_the_actuator_component(change, f, a_rel):
    """The describing functions of many amplitudes at once (numpy coil bank) equal the Actuator
    component stepped four amplitudes at a time, from the linear range into voltage and current
    saturation; voltage limits given per amplitude equal separate runs."""
    import dataclasses

    params = dataclasses.replace(P, **change)
    amps = [0.05, 1.0, 3.0, 10.0, 20.0, 50.0, 0.5, 2.0]
    ref = np.concatenate([_scalar_first_harmonic(params, amps[i : i + 4], f, a_rel) for i in (0, 4)])
    bank = first_harmonic(params, amps, f, a_rel)
    np.testing.assert_allclose(bank, ref, rtol=1e-9)
    assert np.ptp(np.abs(ref)) > 0.1  # the amplitudes reach saturation: the test sees the nonlinearity
    mixed = first_harmonic(P, [3.0, 3.0], 300.0, vmax=[75.0, 150.0])
    np.testing.assert_allclose(
        mixed, [first_harmonic(with_vmax(P, V), [3.0], 300.0)[0] for V in (75.0, 150.0)], rtol=1e-12
    )
