"""Our FMUs refuse bad parameter values at initialization and say why (through the FMI log),
instead of a bare "status 4 (fatal)"; the run ends with exit 3 and one line. (Non-finite values
never reach them from a run file or an .ssd: the schema refuses those, exit 2.)"""

import pytest

from conftest import cli


@pytest.mark.parametrize(
    "table,line,needle",
    [
        ("controller", 'design = "nope"', "unknown controller design 'nope'; known: ['eq18', 'eq20A'"),
        ("controller", "Ts = 0.0", "sample period Ts must be positive"),
        ("actuator", "V_max = -150.0", "actuator: V_max must be a positive finite number, got -150.0"),
        ("actuator", "V_max = 0.0", "actuator: V_max must be a positive finite number, got 0.0"),
    ],
)
def test_bad_parameter_is_refused_with_its_reason(run_file, tmp_path, fmu_dir, table, line, needle):
    r = cli(
        "run",
        str(run_file(f"stop_time = 0.001\nstep = 1e-5\n[parameters.{table}]\n{line}\n")),
        "-o",
        str(tmp_path / "x.mcap"),
    )
    assert r.returncode == 3 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    assert needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
