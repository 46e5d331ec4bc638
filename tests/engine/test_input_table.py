"""Inputs driven from a CSV table (run file ``[[inputs]]``), as fmpy's ``input`` drives them."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

from amb_cosim.orchestrator.engine.config.input_table import TableInput
from amb_cosim.orchestrator.engine.readback.readback import info, read_signals

from conftest import PULSE, cli, hammer_toml
from reference_fmus import reference_fmus
from systems import small_system

# a ramp, a step at 0.5 s (the time twice), a ramp back, flat from 1.2 s; 0/1 for the Boolean
DRIVE = """time,Float64_continuous_input,Float64_discrete_input,Int32_input,Boolean_input
0.0,0.0,0.0,0,0
0.5,1.0,2.0,3,1
0.5,-1.0,5.0,4,0
1.2,2.0,-1.0,7,1
1.55,2.0,1.5,-2,1
"""
OUTPUTS = ["Float64_continuous_output", "Float64_discrete_output", "Int32_output", "Boolean_output"]
#: FMI 3.0's other types too: a Float32 (interpolated in double, values exact in single precision)
#: and a UInt8 (held)
DRIVE_3 = {"Float32_continuous_input": ["0", "0.5", "0.25", "1.5", "1.5"], "UInt8_input": ["0", "200", "255", "3", "9"]}


def drive(fmi: str) -> tuple[str, list[str]]:
    """The table text and the outputs that show it, for Feedthrough ``fmi``."""
    if fmi == "2.0":
        return DRIVE, OUTPUTS
    lines = DRIVE.splitlines()
    lines[0] += "," + ",".join(DRIVE_3)
    for i, extra in enumerate(zip(*DRIVE_3.values()), start=1):
        lines[i] += "," + ",".join(extra)
    return "\n".join(lines) + "\n", OUTPUTS + [c.replace("input", "output") for c in DRIVE_3]


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_feedthrough_driven_by_a_table_as_fmpy_drives_it(tmp_path, fmu_dir, fmi):
    """Both masters set the inputs from the table at every communication point t_k before the
    step. We read Feedthrough's outputs at t_k after setting its inputs (the outputs of t_k),
    fmpy after the step from t_k (so its row at t_k+1 shows the inputs of t_k): our trace
    equals fmpy's one row later, bit for bit, and the start row."""
    fmu = reference_fmus()[f"Feedthrough_{fmi}"]
    table, outputs = drive(fmi)
    (tmp_path / "drive.csv").write_text(table)
    small_system(tmp_path, "f", {"ft": fmu})
    (tmp_path / "f.toml").write_text(
        'system = "f.ssd"\nstop_time = 2.0\nstep = 0.05\n[[inputs]]\nfile = "drive.csv"\ninstance = "ft"\n'
    )
    r = cli("run", str(tmp_path / "f.toml"), "-o", str(tmp_path / "f.mcap"), "-q")
    assert r.returncode == 0, r.stderr
    ours = read_signals(tmp_path / "f.mcap")["/ft"]
    assert "drive.csv" in info(tmp_path / "f.mcap")["attachments"]  # the run is reproducible from its file
    ref = simulate_fmu(
        str(fmu),
        stop_time=2.0,
        step_size=0.05,
        output_interval=0.05,
        input=read_csv(tmp_path / "drive.csv"),
        output=outputs,
    )
    np.testing.assert_array_equal(ours["t"], ref["time"])
    for v in outputs:
        a, b = np.asarray(ours[v], dtype=float), np.asarray(ref[v], dtype=float)
        np.testing.assert_array_equal(a[:-1], b[1:], err_msg=v)
        assert a[0] == b[0]
    y = dict(zip(OUTPUTS, (np.asarray(ours[v], dtype=float) for v in OUTPUTS)))
    k = {t: round(t / 0.05) for t in (0.25, 0.45, 0.5, 0.55, 1.0, 1.2, 1.5, 2.0)}
    # by hand: interpolated continuous Real, held discrete Real, Integer and Boolean
    assert y["Float64_continuous_output"][k[0.25]] == pytest.approx(0.5)
    assert y["Float64_continuous_output"][k[0.5]] == -1.0  # after the step
    assert y["Float64_continuous_output"][k[0.55]] == pytest.approx(-1 + 3 * 0.05 / 0.7)
    assert y["Float64_continuous_output"][k[2.0]] == 2.0  # the last value held
    assert y["Float64_discrete_output"][k[0.45]] == 0.0 and y["Float64_discrete_output"][k[0.5]] == 5.0
    assert y["Float64_discrete_output"][k[1.0]] == 5.0 and y["Float64_discrete_output"][k[1.2]] == -1.0
    assert y["Int32_output"][k[0.5]] == 4 and y["Int32_output"][k[1.5]] == 7 and y["Int32_output"][k[2.0]] == -2
    assert y["Boolean_output"][k[0.45]] == 0 and y["Boolean_output"][k[1.2]] == 1
    if fmi == "3.0":
        f32, u8 = (np.asarray(ours[v], dtype=float) for v in ("Float32_continuous_output", "UInt8_output"))
        assert f32[k[0.25]] == 0.25 and f32[k[0.5]] == 0.25 and u8[k[0.5]] == 255 and u8[k[1.5]] == 3


def test_column_semantics_between_and_beyond_the_rows():
    t = [0.0, 1.0, 1.0, 3.0]
    ramp, held = TableInput(t, [0.0, 2.0, -2.0, 2.0], held=False), TableInput(t, [0.0, 2.0, -2.0, 2.0], held=True)
    assert [ramp(x) for x in (-1.0, 0.25, 1.0, 2.0, 3.0, 9.0)] == [0.0, 0.5, -2.0, 0.0, 2.0, 2.0]
    assert [held(x) for x in (-1.0, 0.25, 0.999, 1.0, 2.0, 9.0)] == [0.0, 0.0, 0.0, -2.0, -2.0, 2.0]
    assert held(1.0 - 1e-12) == -2.0  # times equal within 1e-9 relative, as fmpy
    assert held.next_change(0.2) == 1.0 and held.next_change(1.0) == 3.0 and held.next_change(3.0) == math.inf
    # one constant program only where the value cannot change: the compiled loop's blocks
    assert held.terms_over(1.0, 2.9) == [("set", -2.0)] and held.terms_over(0.5, 1.0) is None
    assert ramp.terms_over(1.1, 1.2) is None and ramp.terms_over(3.0, 9.0) == [("set", 2.0)]
    assert ramp.terms_over(-2.0, -1.0) == [("set", 0.0)]


@pytest.mark.parametrize("fast", [True, False], ids=["compiled", "python"])
def test_a_hammer_from_a_table_equals_the_impulse_event(tmp_path, fmu_dir, fast):
    """The hammer pulse written as a table (the force's steps as repeated times) drives the rotor
    to the same trace, bit for bit, as the impulse event; in the compiled loop too."""
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.config.runfile import read_run
    from amb_cosim.orchestrator.engine.observe.recorder import MemoryRecorder
    from amb_cosim.orchestrator.engine.run import load

    inst, var, t_on, dur, amp = PULSE
    (tmp_path / "hammer.csv").write_text(
        f"time,{inst}.{var}\n0,0\n{t_on!r},0\n{t_on!r},{amp!r}\n{t_on + dur!r},{amp!r}\n{t_on + dur!r},0\n"
    )
    (tmp_path / "event.toml").write_text(hammer_toml(stop=0.02, log={"rotor": ["y_*"]}))
    text = hammer_toml(stop=0.02, log={"rotor": ["y_*"]})
    text = (
        text[: text.index("[[events]]")] + '[[inputs]]\nfile = "hammer.csv"\n' + text[text.index("[log.variables]") :]
    )
    (tmp_path / "table.toml").write_text(text)
    traces = {}
    for name in ("event", "table"):
        sim = load(read_run(tmp_path / f"{name}.toml"), extensions=amb_extensions(2))
        sim.fast_path = fast
        rec = MemoryRecorder()
        try:
            assert sim.run([rec]).status == "ok"
        finally:
            sim.system.close()
        assert sim.loop == ("compiled" if fast else "python")
        traces[name] = rec["rotor"]["y_1x"]
    np.testing.assert_array_equal(traces["table"], traces["event"])
    assert np.max(np.abs(traces["table"])) > 20e-6  # the rotor was hit


@pytest.mark.parametrize(
    "table,toml,needle",
    [
        (
            "time,Float64_continuous_input\n0,1\n0.5,x\n",
            'instance = "ft"',
            "drive.csv line 3, column 'Float64_continuous_input': 'x' is not a number",
        ),
        (
            "time,Float64_continuous_input\n0,1\n0.5,2\n0.4,3\n",
            'instance = "ft"',
            "drive.csv line 4: time 0.4 s is before the row above (0.5 s)",
        ),
        (
            "time,Float64_continuous_inptu\n0,1\n",
            'instance = "ft"',
            "has no variable 'Float64_continuous_inptu'; did you mean Float64_continuous_input",
        ),
        ("time,Float64_continuous_input\n0,1\n", "", "column 'Float64_continuous_input' must be 'instance.variable'"),
        (
            "time,ft.Float64_continuous_output\n0,1\n",
            "",
            "ft.Float64_continuous_output is a Real output, not a Real, Integer or Boolean input",
        ),
        (
            "time,ft.Float64_continuous_input\n0,1\n",
            "",
            "ft.Float64_continuous_input is connected from src.Float64_continuous_output",
        ),
        ("speed,ft.Float64_continuous_input\n0,1\n", "", "the header must be 'time' and then one column per input"),
    ],
)
def test_a_bad_table_is_one_line_naming_file_line_and_column(tmp_path, table, toml, needle):
    refs = reference_fmus()
    (tmp_path / "drive.csv").write_text(table)
    connect = [("src.Float64_continuous_output", "ft.Float64_continuous_input")] if "connected" in needle else []
    small_system(tmp_path, "f", {"ft": refs["Feedthrough_2.0"], "src": refs["Feedthrough_2.0"]}, connect)
    (tmp_path / "f.toml").write_text(
        f'system = "f.ssd"\nstop_time = 1.0\nstep = 0.1\n[[inputs]]\nfile = "drive.csv"\n{toml}\n'
    )
    r = cli("run", str(tmp_path / "f.toml"), "-o", str(tmp_path / "f.mcap"), "-q")
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
