"""One schema for every table of a run file: the mutation-fuzz findings of the issue, each refused
in one line that names the key, before any FMU is loaded; the recording-size bound."""

import tomllib

import pytest
import tomli_w

from amb_cosim.orchestrator.engine.config.recording_size import BYTES_PER_VALUE
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.errors import UserError
from amb_cosim.orchestrator.engine.readback.readback import info

from conftest import LANTTO, cli

HAMMER = tomllib.loads((LANTTO / "hammer.toml").read_text())
HAMMER["system"] = (LANTTO / "system.ssd").as_posix()


def edited(change) -> str:
    """The shipped hammer run file (system by absolute path) after ``change(doc)``, as TOML."""
    doc = tomllib.loads(tomli_w.dumps(HAMMER))
    change(doc)
    return tomli_w.dumps(doc)


def put(path: str, value):
    """A change setting the dotted ``path`` (``events.0.time``) to ``value``."""

    def change(doc):
        *head, last = path.split(".")
        for k in head:
            doc = doc[int(k)] if isinstance(doc, list) else doc.setdefault(k, {})
        doc[last] = value

    return change


def rename(table: str, old: str, new: str):
    def change(doc):
        d = doc[table] if table else doc
        d[new] = d.pop(old)

    return change


#: (a change of the shipped hammer.toml, what the one line must say)
CASES = [
    (put("output", 0), "output: must be a table, got 0"),
    (put("log", 200), "log: must be a table, got 200"),
    (put("events", [""]), "events[0]: must be a table, got ''"),
    (rename("log", "every", "evry"), "log: unknown key 'evry' (did you mean 'every'?"),
    (rename("output", "file", "fiel"), "output: unknown key 'fiel' (did you mean 'file'?"),
    (rename("", "events", "eventz"), "unknown key 'eventz' (did you mean 'events'?"),
    (rename("", "start", "strat"), "unknown key 'strat' (did you mean 'start'?"),
    (put("parameters.actuator", 5e-324), "parameters.actuator: must be a table, got 5e-324"),
    (put("parameters.actuator.Ts", {}), "parameters.actuator.Ts: must be a number, true/false or a string, got {}"),
    (put("parameters.actuator.i_max", float("nan")), "parameters.actuator.i_max: must be a finite number"),
    (put("stop_time", 1e300), "is 1e+305 steps, more than 1e+09"),
    (put("stop_time", float("inf")), "stop_time: must be a finite number, got inf"),
    (put("step", float("nan")), "step: must be a finite number, got nan"),
    (put("step", 0.5), "step = 0.5 s is longer than the run (0.3 s)"),
    (put("step", 7e-5), "is not a whole number of steps"),
    (put("events.0.time", float("nan")), "events[0].time: must be a finite number, got nan"),
    (put("events.0.time", 0.5), "events[0]: time = 0.5 s is outside the run (0 s to 0.3 s)"),
    (put("events.0.kind", "hammer"), "events[0]: unknown event kind 'hammer'"),
    (put("events.0.duration", "1e-3"), "events[0].duration: must be a number, got '1e-3'"),
    (put("events.0.duration", 0.0), "events[0].duration: must be greater than 0"),
    (put("events.0.amplitude", True), "events[0].amplitude: must be a number, got True"),
    (put("events.0.phase", 3), "events[0]: unknown key 'phase'"),
    (put("events.0.target", "rotor"), "events[0].target: must be 'instance.variable'"),
    (put("log.every", 0), "log.every: must be greater than or equal to 1"),
    (put("log.every", 1.5), "log.every: must be a integer"),
    (put("log.variables", {"rotor": "y_*"}), "log.variables.rotor: must be a list"),
    (put("limits", {"rotor.y_*": -1.0}), 'limits."rotor.y_*": must be greater than 0'),
    (put("settle", {"window": 1.0, "time_limit": 0.5}), "settle: time_limit = 0.5 s must be at least one window"),
    (put("steps", {"controller": 2.0}), "steps.controller: must be a integer"),
    (put("coupling", "jacobbi"), "coupling: must be 'gauss-seidel' or 'jacobi'"),
    (put("swap", {"controller": 3}), "swap.controller: must be a string"),
    (put("output.max_gigabytes", 0), "output.max_gigabytes: must be greater than 0"),
]


@pytest.mark.parametrize("change,needle", CASES, ids=[c[1][:40] for c in CASES])
def test_each_finding_is_one_line_naming_the_key(tmp_path, change, needle):
    p = tmp_path / "r.toml"
    p.write_text(edited(change))
    with pytest.raises(UserError) as e:
        read_run(p)
    msg = str(e.value)
    assert needle in msg and msg.startswith(str(p)) and "\n" not in msg, msg


@pytest.mark.slow
def test_the_cli_refuses_before_loading_anything(tmp_path):
    cache = tmp_path / "empty_cache"
    cache.mkdir()
    for i, (change, needle) in enumerate(CASES[:8]):
        p = tmp_path / f"r{i}.toml"
        p.write_text(edited(change))
        r = cli("run", str(p), env={"AMB_COSIM_FMU_DIR": str(cache)})
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and needle in lines[0], r.stderr
    assert list(cache.iterdir()) == []


def test_the_shipped_run_files_pass():
    """Every run file of every shipped machine (a TOML naming a ``system``) passes the schema."""
    import tomllib

    from amb_cosim.models import DATA

    runs = [f for f in sorted(DATA.glob("*/*.toml")) if "system" in tomllib.loads(f.read_text())]
    assert len(runs) >= 15 and LANTTO / "hammer.toml" in runs
    for f in runs:
        read_run(f)


def test_a_value_of_the_wrong_type_for_the_fmu_is_refused(run_file, fmu_dir):
    """``i_max = ""`` passes the schema (a string is a value) but not the FMU's Real."""
    r = cli("run", str(run_file('stop_time = 0.01\nstep = 1e-5\n[parameters.actuator]\ni_max = ""\n')))
    assert r.returncode == 2 and "parameters.actuator.i_max: i_max is a Real, got ''" in r.stderr, r.stderr


def test_a_recording_too_large_is_refused_with_its_estimated_size(run_file, fmu_dir):
    r = cli("run", str(run_file("stop_time = 30.0\nstep = 1e-5\n[output]\nmax_gigabytes = 0.5\n")), "-q")
    # 3,000,001 samples x (16 + 27 + 5) values: time and outputs of rotor, actuator and controller
    # (the actuator's 26 outputs and the time); at the 6.1 bytes per value of the size estimate
    assert (
        r.returncode == 2
        and "3,000,001 samples x 48 values = 1.44e+08 values, an estimated 0.878 GB" in r.stderr
        and "above [output] max_gigabytes = 0.5;" in r.stderr
    ), r.stderr


@pytest.mark.slow
def test_the_size_estimate_matches_a_real_recording(run_file, tmp_path, fmu_dir):
    out, p = tmp_path / "h.mcap", tmp_path / "h.toml"
    p.write_text(edited(put("stop_time", 0.1)))
    r = cli("run", str(p), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    d = info(out)
    values = sum(ch["messages"] * len(ch["signals"]) for t, ch in d["channels"].items() if t != "/events")
    ratio = out.stat().st_size / (values * BYTES_PER_VALUE["cdr"])
    assert 0.7 < ratio < 1.3, ratio
