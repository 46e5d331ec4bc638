"""An FMU's own log lines: its warnings and errors on /events by default, every line with
``run --fmu-log`` (debug logging on, all categories), each named by its instance with its
category and FMI status at the communication point whose step logged it, in both stepping loops."""

import numpy as np
import pytest
from mcap.reader import make_reader
from test_faults import system

from amb_cosim.orchestrator.engine.readback.readback import read_events

from conftest import cli
from fault_fmu import build


@pytest.fixture(scope="module")
def fault_fmu(tmp_path_factory):
    return build(tmp_path_factory.mktemp("fault"))


def fmu_lines(out):
    return [e for e in read_events(out) if e["name"] == "fault"]


def stamp(e) -> float:
    return e["timestamp"]["sec"] + e["timestamp"]["nsec"] * 1e-9


@pytest.mark.parametrize("loop", [[], ["--python-loop"]], ids=["compiled", "python"])
def test_warnings_reach_the_events_channel_by_default(tmp_path, fault_fmu, fmu_dir, loop):
    run = system(tmp_path, fault_fmu, fmu_dir, 5)  # warns from t = 0.005 s
    out = tmp_path / "w.mcap"
    r = cli("run", str(run), "-o", str(out), "-q", *loop)
    assert r.returncode == 0, r.stderr
    lines = fmu_lines(out)
    assert {(e["category"], e["status"], e["level"]) for e in lines} == {("logStatusWarning", "Warning", 3)}
    t = np.array([stamp(e) for e in lines])
    np.testing.assert_allclose(t, 0.005 + 1e-4 * np.arange(50), atol=1e-12)  # each at its step's start
    assert all(e["message"] == f"above the limit at {x:.6g}" for e, x in zip(lines, t))
    assert "FMU log          50 line(s) on /events (warnings and errors)" in r.stdout
    assert "above the limit" not in r.stderr
    with open(out, "rb") as f:  # the file in log-time order, the rows and the lines
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert times == sorted(times) and len(times) > 150


def test_fmu_log_switches_debug_logging_on_and_prints_every_line(tmp_path, fault_fmu, fmu_dir):
    run = system(tmp_path, fault_fmu, fmu_dir, 5)
    out = tmp_path / "d.mcap"
    r = cli("run", str(run), "-o", str(out), "--fmu-log")
    assert r.returncode == 0, r.stderr
    lines = fmu_lines(out)
    ok = [e for e in lines if e["status"] == "OK"]
    assert len(ok) == 100 and len(lines) == 150
    assert [e["message"] for e in ok] == [f"step from {k * 1e-4:.6g}" for k in range(100)]
    assert {e["level"] for e in ok} == {2} and {e["category"] for e in ok} == {"logAll"}
    assert "[0.0051 s] fault logAll OK: step from 0.0051" in r.stderr
    assert "[0.0051 s] fault logStatusWarning Warning: above the limit at 0.0051" in r.stderr
    assert "FMU log          150 line(s) on /events (debug logging on)" in r.stdout


def test_a_failing_step_names_the_fmus_message(tmp_path, fault_fmu, fmu_dir):
    """pythonfmu logs the raised exception with the Fatal status: it ends the one-line error, and
    it is on /events as the FMU's own line at the step's time."""
    run = system(tmp_path, fault_fmu, fmu_dir, 1)
    out = tmp_path / "e.mcap"
    r = cli("run", str(run), "-o", str(out), "-q")
    assert r.returncode == 3
    assert "component 'fault': fmi2DoStep failed at t = 0.005 s: " in r.stderr
    assert "injected fault: do_step raises" in r.stderr
    (line,) = fmu_lines(out)
    assert (line["status"], line["level"]) == ("Fatal", 5) and stamp(line) == pytest.approx(0.005)
    assert "RuntimeError('injected fault: do_step raises')" in line["message"]
