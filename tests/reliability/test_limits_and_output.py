"""Divergence stops a run at a limit (exit 1, file finished); bad output paths and non-finite
numbers are refused before any FMU is loaded (exit 2)."""

import pytest

from amb_cosim.orchestrator.amb.runtime.amb_stats import recorded_figures
from amb_cosim.orchestrator.engine.readback.readback import info, read_events

from conftest import LANTTO, cli

DIVERGING = """stop_time = 0.3
step = 1e-5
start = "rest"
[parameters.rotor]
g = 0.0
[parameters.actuator]
linear = true
[parameters.controller]
gain = 10.0
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.0
amplitude = 500.0
duration = 1e-3
"""


@pytest.mark.slow
def test_a_diverging_run_stops_at_the_default_limit(run_file, tmp_path, fmu_dir):
    """Gain 10 with the linear actuator (it reached 6e278 m, reported ok): the machine's default
    limits stop it, first where the rotor reaches the stator poles (the 0.55 mm air gap); with the
    poles neither simulated nor a limit, at 10 x the 250 um retainer clearance."""
    out = tmp_path / "div.mcap"
    r = cli("run", str(run_file(DIVERGING)), "-o", str(out), "-q")
    assert r.returncode == 1, r.stderr
    assert "limit reached: actuator.stator_contact_" in r.stderr and "(the rotor on the stator poles)" in r.stderr, (
        r.stderr
    )
    d = info(out)
    assert d["status"] == "diverged" and d["end"] < 0.3
    assert max(recorded_figures(out, d)["peak"].values()) < 0.55e-3 * 1.5  # stopped at the poles, not at 1e278
    assert any("limit reached" in e["message"] for e in read_events(out))
    no_poles = (
        DIVERGING.replace("linear = true", "linear = true\nstator_stiffness = 0.0")
        + '[limits]\n"actuator.stator_contact_*" = inf\n'
    )
    r = cli("run", str(run_file(no_poles)), "-o", str(out), "-q")
    assert r.returncode == 1, r.stderr
    assert "limit reached: rotor." in r.stderr and "beyond +/-0.0025 at t = " in r.stderr, r.stderr
    assert max(recorded_figures(out, info(out))["peak"].values()) < 0.0025 * 1.5


def test_run_file_limits_override_and_must_match(run_file, tmp_path, fmu_dir):
    out = tmp_path / "lim.mcap"
    r = cli(
        "run",
        str(run_file(DIVERGING.replace("stop_time = 0.3", "stop_time = 0.05") + '[limits]\n"rotor.y_1x" = 1e-5\n')),
        "-o",
        str(out),
        "-q",
    )
    assert r.returncode == 1 and "limit reached: rotor.y_1x" in r.stderr and "+/-1e-05" in r.stderr, r.stderr
    r = cli("run", str(run_file(DIVERGING + '[limits]\n"rotor.nothing_*" = 1.0\n')), "-o", str(out), "-q")
    assert r.returncode == 2 and "'rotor.nothing_*' matches no double output" in r.stderr, r.stderr


def test_a_default_limit_switches_off_on_an_output_the_run_does_not_log(run_file, tmp_path, fmu_dir):
    """``"actuator.stator_contact_*" = inf`` with only the rotor logged: the flags are neither
    logged nor connected, and the run still takes the switch (it was refused as matching nothing);
    the diverging loop then stops at the rotor's default limit."""
    out = tmp_path / "off.mcap"
    r = cli(
        "run",
        str(
            run_file(
                DIVERGING.replace("stop_time = 0.3", "stop_time = 0.01")
                + '[limits]\n"actuator.stator_contact_*" = inf\n[log]\nvariables = { rotor = ["y_*"] }\n'
            )
        ),
        "-o",
        str(out),
        "-q",
    )
    assert r.returncode == 1 and "matches no double output" not in r.stderr, r.stderr
    assert "limit reached: rotor." in r.stderr and "stator" not in r.stderr  # the rotor's default still holds


@pytest.mark.parametrize(
    "output,needle",
    [
        ("{tmp}", "is a directory"),
        ("{tmp}/missing/x.mcap", "does not exist"),
        ("/proc/x.mcap", "not writable"),
    ],
)
def test_bad_output_path_is_refused_before_loading(run_file, tmp_path, output, needle):
    cache = tmp_path / "empty_cache"
    cache.mkdir()
    r = cli("run", str(run_file(DIVERGING)), "-o", output.format(tmp=tmp_path), env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(cache.iterdir()) == []  # nothing was built or loaded


@pytest.mark.parametrize("line", ["step = nan", "stop_time = inf", "start_time = -inf"])
def test_non_finite_numbers_are_refused(tmp_path, line):
    key = line.split()[0]
    text = {"step": "step = 1e-5", "stop_time": "stop_time = 0.1", "start_time": "start_time = 0.0"}
    body = f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = 0.1\nstep = 1e-5\nstart_time = 0.0\n'
    p = tmp_path / "r.toml"
    p.write_text(body.replace(text[key], line))
    r = cli("run", str(p))
    assert r.returncode == 2 and "must be a finite number" in r.stderr, r.stderr
