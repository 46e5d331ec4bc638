"""The sensitivity measured on the co-simulated Lantto machine (multisine injection, ISO 14839-3)
against the linear loop of the same run: the same peak with the linear actuator; with the
nonlinear one, the linear loop at the actuator's own small-signal constants; the command's
table, figure and refusals."""

import dataclasses
import json

import numpy as np
import pytest

from amb_cosim.components.actuator import Actuator, ActuatorParams
from amb_cosim.orchestrator.amb.analysis import sensitivity_measure as sm
from amb_cosim.orchestrator.amb.analysis.analyze import loop_from_run

from conftest import LANTTO, cli


@pytest.fixture
def linear_run(run_file):
    return run_file('stop_time = 0.1\nstep = 1e-5\nstart = "levitated"\n[parameters.actuator]\nlinear = true\n')


def test_measured_peak_of_the_linear_machine_is_the_linear_loops(linear_run, fmu_cache):
    """Linear actuator, at rest: the measured largest singular value of the 4 x 4 S at the plant
    input peaks within 2 % in level and 1 % in frequency of the linear loop's peak (the rigid-body
    region near 80 Hz); every line below 500 Hz within 2 % of the linear loop's value there."""
    (m,) = sm.measure(linear_run, [0.0], band=(20.0, 500.0), coarse=40)
    loop, gain, _ = loop_from_run(linear_run)
    level, freq = sm.peak(m.sigma("measured", "xy"), m.lines)
    lin_level, lin_freq = sm.linear_peak(loop, 0.0, gain, "input", "xy", (20.0, 500.0))
    assert 70.0 < lin_freq < 90.0 and lin_level > 1.9
    assert abs(level / lin_level - 1) < 0.02 and abs(freq / lin_freq - 1) < 0.01, (level, freq, lin_level, lin_freq)
    ratio = m.sigma("measured", "xy") / m.sigma("linear", "xy")
    assert np.max(np.abs(ratio - 1)) < 0.02, ratio


@pytest.mark.slow
def test_the_nonlinear_machine_measures_at_its_own_small_signal_constants(fmu_cache):
    """The shipped hammer's nonlinear actuator at rest (x axis: no load) linearizes to h_f 336 N/A
    and c 1.78e6 N/m (the zero-load values of Lantto 1999 Sec 4.2), not Table C2's nominal 280 N/A
    and 2.3e6 N/m that the linear loop uses: the measured x-axis sensitivity below 500 Hz is the
    linear loop's with the actuator's own constants (within 3 % at every line), and its peak lies
    well above the nominal loop's (near 115 Hz instead of 80 Hz), within 2 % in level and 5 % in
    frequency of the own-constants loop's."""
    run = LANTTO / "hammer.toml"
    (m,) = sm.measure(run, [0.0], band=(20.0, 500.0), coarse=40)
    machine_actuator = loop_from_run(run)[0].actuator
    h_f, c = Actuator(machine_actuator).linearization()
    assert h_f == pytest.approx(336.4, rel=0.01) and c == pytest.approx(1.78e6, rel=0.01)
    own, gain, _ = loop_from_run(run, parameters={"actuator": {"h_f0": h_f, "c0": c}})
    S = sm.linear_sensitivity(own, 0.0, gain, "input", m.lines)
    sx = np.linalg.svd(S[:, :2, :2], compute_uv=False)[:, 0]
    assert np.max(np.abs(m.sigma("measured", "x") / sx - 1)) < 0.03
    nominal = loop_from_run(run)[0]
    _, f_nominal = sm.linear_peak(nominal, 0.0, gain, "input", "x", (20.0, 500.0))
    level, freq = sm.peak(m.sigma("measured", "x"), m.lines)
    own_level, own_freq = sm.linear_peak(own, 0.0, gain, "input", "x", (20.0, 500.0))
    # (a broad peak: its frequency is far less certain than its level)
    assert freq > 1.3 * f_nominal and abs(freq / own_freq - 1) < 0.05 and abs(level / own_level - 1) < 0.02
    assert isinstance(machine_actuator, ActuatorParams)


@pytest.mark.slow
def test_at_540_hz_the_machine_measures_as_its_operating_point_loop(fmu_cache):
    """``analyze --at operating-point``'s loop (the nonlinear actuator linearized per channel at
    the levitated rest, its motion voltage included) is the small-signal limit of the co-simulated
    machine at 540 Hz: per axis the peaks within 2 % in level and 1 % in frequency at the run's
    10 us step; with a 4 x finer step (the controller sampling with it) every difference shrinks
    about 4 x (first order in the step: the co-simulation's discretization), the narrow 1242 Hz mode
    of the whole loop to within 1 % in level and 0.1 % in frequency. Without the motion voltage the
    linear loop misses that mode's level by more than 2 %, the nominal loop by more than 5 %."""
    run = LANTTO / "hammer.toml"
    loop, gain, _ = loop_from_run(run, at="operating-point")

    def rows(loop_, m) -> dict:
        return {r["axis"]: r for r in sm.report([m], loop_, gain, "input", (10.0, 2000.0))}

    (m,) = sm.measure(run, [540.0])
    (fine,) = sm.measure(run, [540.0], step=2.5e-6, parameters={"controller": {"Ts": 2.5e-6}})
    coarse_rows, fine_rows = rows(loop, m), rows(loop, fine)
    for axis in ("x", "y"):
        r = coarse_rows[axis]
        assert abs(r["level_difference"]) < 0.02 and abs(r["frequency_difference"]) < 0.01, r
    for axis, r in fine_rows.items():
        assert abs(r["level_difference"]) < 0.35 * abs(coarse_rows[axis]["level_difference"]), (axis, r)
        assert abs(r["level_difference"]) < 0.01, r
    xy = fine_rows["xy"]
    assert 1230 < xy["linear_frequency_hz"] < 1255 and abs(xy["frequency_difference"]) < 1e-3, xy
    still = dataclasses.replace(loop, operating_point=dataclasses.replace(loop.operating_point, motion=()))
    assert abs(rows(still, fine)["xy"]["level_difference"]) > 0.02
    nominal, _, _ = loop_from_run(run)
    assert abs(rows(nominal, fine)["xy"]["level_difference"]) > 0.05


def test_the_command_writes_its_table_and_figure_and_refuses_bad_input(linear_run, fmu_cache, tmp_path):
    out = tmp_path / "sens"
    r = cli("sensitivity", str(linear_run), "--speeds", "0", "-o", str(out), "--json", str(tmp_path / "s.json"))
    assert r.returncode == 0, r.stderr
    assert "measured by co-simulation" in r.stdout
    rows = json.loads((tmp_path / "s.json").read_text())
    xy = next(x for x in rows if x["axis"] == "xy")
    assert abs(xy["level_difference"]) < 0.03, xy
    assert (out / "sensitivity_input.png").stat().st_size > 10_000
    table = np.genfromtxt(out / "sensitivity_input.csv", delimiter=",", names=True)
    assert len(table) > 80 and np.all(table["speed_hz"] == 0.0) and np.all(np.diff(table["frequency_hz"]) > 0)
    assert table["frequency_hz"][0] == 10.0 and table["frequency_hz"][-1] == 2000.0
    assert np.all(table["measured_xy"] > 0) and np.all(np.isfinite(table["linear_xy"]))
    for args, why in (
        (("--speeds", "fast"), "--speeds takes"),
        (("--amplitude", "-1"), "--amplitude must be a positive number"),
    ):
        r = cli("sensitivity", str(linear_run), *args, "-o", str(out))
        assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
