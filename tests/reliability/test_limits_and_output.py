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


HAMMER_SHORT = "stop_time = 0.001\nstep = 1e-5\n"


def test_an_output_that_is_an_input_is_refused_and_the_input_kept(run_file, tmp_path, fmu_dir):
    """`run v.toml -o v.toml` (and the same through a hard link, the .ssd, a swapped-in FMU or an
    FMU the .ssd names): exit 2, one line, the input byte for byte as it was."""
    import os
    import shutil

    run = run_file(HAMMER_SHORT, name="v.toml")
    swapped = tmp_path / "ctrl.fmu"
    shutil.copy2(fmu_dir / "AmbController.fmu", swapped)
    os.link(run, tmp_path / "hard.toml")
    cases = [
        (["run", str(run), "-o", str(run)], run),
        (["run", str(run), "-o", str(tmp_path / "hard.toml")], run),
        (["run", str(run), "-o", str(LANTTO / "system.ssd")], LANTTO / "system.ssd"),
        (["run", str(run), "--swap", f"controller={swapped}", "-o", str(swapped)], swapped),
        (["run", str(run), "-o", str(fmu_dir / "AmbRotor.fmu")], fmu_dir / "AmbRotor.fmu"),
        (["export-ssp", str(run), "-o", str(run)], run),
        (["export-ssp", str(run), "-o", str(fmu_dir / "AmbActuator.fmu")], fmu_dir / "AmbActuator.fmu"),
    ]
    for args, victim in cases:
        before = victim.read_bytes()
        r = cli(*args)
        assert r.returncode == 2 and "is an input of the run" in r.stderr and "Traceback" not in r.stderr, (
            args,
            r.stderr,
        )
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert victim.read_bytes() == before, args


def test_special_files_and_folders_are_refused_as_outputs(run_file, tmp_path):
    """A FIFO (which would block the open), a directory for export-ssp: one line, exit 2, at once."""
    import os

    run = run_file(HAMMER_SHORT)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for cmd in ("run", "export-ssp"):
        r = cli(cmd, str(run), "-o", str(fifo))
        assert r.returncode == 2 and "not a regular file" in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert fifo.exists() and not fifo.is_file()
    r = cli("export-ssp", str(run), "-o", str(tmp_path))
    assert r.returncode == 2 and "is a directory" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_negative_start_time_is_refused_before_anything_runs(run_file, tmp_path):
    """A recording's times are unsigned: a run from t < 0 is refused in one line (it used to run to
    the end and then lose its whole recording)."""
    out = tmp_path / "neg.mcap"
    r = cli("run", str(run_file("start_time = -0.01\nstop_time = 0.001\nstep = 1e-5\n")), "-o", str(out))
    assert r.returncode == 2 and "start_time = -0.01 s must be >= 0" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
