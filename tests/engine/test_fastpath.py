"""The compiled stepping loop (orchestrator/engine/step/fastpath.py): the same run as the Python loop,
bit for bit -- signals, the points they are logged at, events, status, message and step count --
with native and pythonfmu FMUs, events of every kind, multirate steps, Jacobi coupling, a limit
that stops the run and an FMU that fails; and the cases it leaves to the Python loop."""

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.observe.observer import Observer
from amb_cosim.orchestrator.engine.observe.recorder import MemoryRecorder
from amb_cosim.orchestrator.engine.run import load

from conftest import LANTTO
from reference_fmus import ending_dahlquist, reference_fmus
from systems import small_system


class Log(Observer):
    """Every sampled (t, k) and every event, in order."""

    def start(self, run):
        self.points, self.events = [], []

    def sample(self, t, k):
        self.points.append((t, k))

    def event(self, t, level, message, origin=None):
        self.events.append((t, level, message))


def run_both(run_file, native=False, fmi=2, **changes):
    """(result, recorder, log, loop) of the Python loop and of the compiled loop."""
    out = []
    for fast in (False, True):
        cfg = read_run(run_file)
        for k, v in changes.items():
            setattr(cfg, k, v)
        sim = load(cfg, extensions=amb_extensions(fmi=fmi, native=native))
        sim.fast_path = fast
        rec, log = MemoryRecorder(), Log()
        try:
            res = sim.run([rec, log])
        finally:
            sim.system.close()
        out.append((res, rec, log, sim.loop, sim.compiled_points))
    return out


def assert_same(a, b, compiled_share=0.0):
    (ra, reca, loga, _, none), (rb, recb, logb, loop, compiled) = a, b
    assert loop == "compiled" and none == 0
    assert compiled >= compiled_share * rb.steps, (compiled, rb.steps)  # points handed to the C loop
    assert (ra.status, ra.message, ra.steps, ra.sim_time) == (rb.status, rb.message, rb.steps, rb.sim_time)
    assert loga.points == logb.points and loga.events == logb.events
    np.testing.assert_array_equal(reca.t, recb.t)
    for inst in reca.data:
        for k, v in reca.data[inst].items():
            np.testing.assert_array_equal(v, recb.data[inst][k], err_msg=f"{inst}.{k}")


def write(tmp_path, body: str, name: str = "run.toml"):
    p = tmp_path / name
    p.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n' + body)
    return p


EVENTS = """
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.002
amplitude = 2000.0
duration = 5e-4
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.004
amplitude = -1500.0
duration = 3e-4
[[events]]
kind = "step"
target = "rotor.Fd_2y"
time = 0.003
value = 300.0
[[events]]
kind = "ramp"
target = "rotor.Omega"
time = 0.001
value = 600.0
duration = 0.004
[[events]]
kind = "sine"
target = "rotor.Fd_1y"
time = 0.005
amplitude = 100.0
frequency = 900.0
until = 0.0062
[[events]]
kind = "parameter"
target = "controller.gain"
time = 0.0065
value = 1.3
"""


@pytest.mark.parametrize("native,fmi", [(True, 2), (False, 2), (False, 3)], ids=["native", "pythonfmu", "fmi3"])
def test_hammer_with_every_event_kind_is_the_same_in_both_loops(tmp_path, fmu_cache, native, fmi):
    """Levitated start, nonlinear actuator, two impulses, a step, a speed ramp, a sine that ends, a
    parameter event; logged every 3rd point: the same samples, events and result in both loops,
    with FMI 2.0 (native and pythonfmu) and FMI 3.0 FMUs (pythonfmu3)."""
    f = write(
        tmp_path,
        'stop_time = 0.01\nstep = 1e-5\nstart = "levitated"\n[parameters.actuator]\nlinear = false\n'
        "[log]\nevery = 3\n" + EVENTS,
    )
    a, b = run_both(f, native=native, fmi=fmi)
    assert a[0].status == "ok"
    assert_same(a, b, 0.98)  # (Python: each point where an event starts or ends)
    assert np.max(np.abs(b[1]["rotor"]["y_1x"])) > 1e-6


def test_a_run_up_runs_compiled(tmp_path, fmu_cache):
    """The shipped compensated run-up's first 0.3 s (a speed ramp over the whole run, the rotor's
    speed-dependent discretization, the compensator): the compiled loop evaluates the ramp itself,
    at every point but its start, and the recordings are the same bit for bit."""
    a, b = run_both(LANTTO / "runup_comp.toml", native=True, stop_time=0.3)
    assert a[0].status == "ok" and a[0].steps == 6000
    assert_same(a, b, 0.999)
    omega = b[1]["rotor"]["beta"]
    assert omega[-1] > omega[len(omega) // 2] > 0  # (the rotor turns, faster and faster)


def test_sines_that_never_end_run_compiled(tmp_path, fmu_cache):
    """Fig 35's growing 500 Hz current disturbance (sines on both x channels without end, each
    stage added on top of the ones before): the compiled loop evaluates the sines itself, in the
    Python loop's order of operations, for every point after the first stage starts; the recordings
    are the same bit for bit."""
    a, b = run_both(LANTTO / "fig35_both_x.toml", native=True, stop_time=0.4)  # the first stages
    assert a[0].status == "ok" and a[0].steps == 40000
    assert_same(a, b, 0.95)
    y = b[1]["rotor"]["p_1x"]
    assert np.max(np.abs(y - y[0])) > 5e-6  # the sines shake the rotor


def test_multirate_and_jacobi(tmp_path, fmu_cache):
    """The controller and compensator every 4th point (Ts = 40 us), the rotor and actuator every
    point, Jacobi coupling, the unbalanced system at speed: the same in both loops."""
    f = tmp_path / "multirate.toml"
    f.write_text(
        f'system = "{(LANTTO / "system_unbalance.ssd").as_posix()}"\nstop_time = 0.01\nstep = 1e-5\n'
        'start = "levitated"\ncoupling = "jacobi"\n[steps]\ncontroller = 4\ncompensator = 4\n'
        "[parameters.controller]\nTs = 4e-5\n[parameters.compensator]\nTs = 4e-5\n"
        "[parameters.rotor]\nunbalance_1 = 8e-4\nOmega = 1000.0\n" + EVENTS
    )
    a, b = run_both(f, native=True)
    assert a[0].status == "ok", a[0].message
    assert_same(a, b, 0.45)


def test_a_limit_stops_both_loops_at_the_same_point(tmp_path, fmu_cache):
    """A displacement limit crossed after the hammer: diverged at the same point with the same message."""
    f = write(
        tmp_path,
        'stop_time = 0.02\nstep = 1e-5\nstart = "levitated"\n[limits]\n"rotor.y_1x" = 5e-5\n'
        '[[events]]\nkind = "impulse"\ntarget = "rotor.Fd_1x"\ntime = 0.001\namplitude = 2500.0\n'
        "duration = 1e-3\n",
    )
    a, b = run_both(f, native=True)
    assert a[0].status == "diverged" and "limit reached: rotor.y_1x" in a[0].message
    assert 0 < a[0].steps < 2000
    assert_same(a, b, 0.9)


def test_a_failing_fmu_stops_both_loops_at_the_same_point(tmp_path, fmu_cache):
    """The controller stepped with a step that is not a whole number of its samples fails at its
    first doStep: the same error (the FMU's own message included) at the same point."""
    f = write(tmp_path, "stop_time = 0.001\nstep = 1e-5\n[parameters.controller]\nTs = 3e-5\n")
    a, b = run_both(f, native=True)
    assert a[0].status == "error" and "not a multiple of the sample period" in a[0].message, a[0].message
    assert_same(a, b)


def test_an_fmi3_fmu_that_asks_to_end_stops_both_loops_at_the_same_point(tmp_path):
    """A third party's FMI 3.0 FMU (Dahlquist, built to set terminateSimulation from 0.5 s on) runs
    in the compiled loop; the end it asks for stops both loops alike (status, message, the last
    point logged)."""
    small_system(tmp_path, "s", {"d": ending_dahlquist()})
    (tmp_path / "s.toml").write_text('system = "s.ssd"\nstop_time = 1.0\nstep = 0.1\n')
    a, b = run_both(tmp_path / "s.toml")
    assert a[0].status == "terminated" and "asked to terminate" in a[0].message, a[0].message
    assert_same(a, b, 0.5)  # (the end came inside a compiled block)
    assert b[1].t[-1] == pytest.approx(0.5)


def test_a_benchmark_system_is_the_same_in_both_loops(tmp_path, fmu_cache):
    """A benchmark system (pythonfmu linear plant, exported design controller)."""
    hz = models.DATA / "wie_bernstein" / "impulse.toml"
    a, b = run_both(hz)
    assert_same(a, b, 0.9)


def test_recordings_and_summaries_are_the_same_in_both_loops(tmp_path, fmu_cache):
    """A saturating hammer (Fig 33's medium impulse at 75 V, +50 % gain) recorded as a user runs
    it (the MCAP recorder, the statistics and the flag events take the compiled loop's blocks at
    once): the same decoded signals, the same events, the same summary figures;
    the json recording (point by point) too; both files are in log-time order."""
    from mcap.reader import make_reader

    from amb_cosim.orchestrator.engine.readback.readback import read_events, read_signals
    from amb_cosim.orchestrator.engine.run import run_config

    out = {}
    for enc in ("cdr", "json"):
        for fast in (False, True):
            cfg = read_run(LANTTO / "fig33_medium.toml")
            cfg.stop_time, cfg.log_encoding = 0.05, enc
            mcap = tmp_path / f"{enc}_{fast}.mcap"
            summary, _ = run_config(cfg, mcap, extensions=amb_extensions(native=True), warn=None, fast_path=fast)
            out[enc, fast] = (summary, read_signals(mcap), read_events(mcap))
            with open(mcap, "rb") as fh:  # events and data in log-time order in the file too
                times = [m.log_time for _, _, m in make_reader(fh).iter_messages(log_time_order=False)]
            assert times == sorted(times), (enc, fast)
    for enc in ("cdr", "json"):
        (sa, ga, ea), (sb, gb, eb) = out[enc, False], out[enc, True]
        assert sa["loop"].startswith("python") and sb["loop"] == "compiled"
        assert sa["peak"] == sb["peak"] and sa["sat_time"] == sb["sat_time"] and sa["steps"] == sb["steps"]
        assert any(v > 0 for v in sa["sat_time"].values())
        assert [(e["level"], e["message"], e["timestamp"]) for e in ea] == [
            (e["level"], e["message"], e["timestamp"]) for e in eb
        ]
        assert any("limit reached" in e["message"] for e in ea)
        assert ga.keys() == gb.keys()
        for topic in ga:
            for k in ga[topic]:
                np.testing.assert_array_equal(ga[topic][k], gb[topic][k], err_msg=f"{enc} {topic}.{k}")


class StopAtFirstBlock(Observer):
    """Requests a stop (as a signal handler does) when it sees the first point after point 0."""

    def __init__(self, stop: list[str]):
        self.stop = stop

    def sample(self, t, k):
        if k and not self.stop:
            self.stop.append("SIGINT")


@pytest.mark.parametrize("budget", [None, 0.0], ids=["default", "no-time"])
def test_a_stop_request_ends_a_compiled_block_early(tmp_path, fmu_cache, monkeypatch, budget):
    """A stop requested while the compiled loop runs a block ends the run after that call of the
    C loop, not at the block's end: the call returns once its rows are full (1024 logged points)
    or its wall-time budget is used (checked every 32 points; a budget of 0 returns at the first
    check), and the stop is honoured there. Point 0 runs in Python."""
    from amb_cosim.orchestrator.engine.step import fastpath

    if budget is not None:
        monkeypatch.setattr(fastpath, "BUDGET", budget)
    f = write(tmp_path, "stop_time = 1.0\nstep = 1e-5\n")  # 100,000 points, blocks of 4096
    sim = load(read_run(f), extensions=amb_extensions(native=True))
    stop: list[str] = []
    sim.stop_requested = stop
    try:
        res = sim.run([StopAtFirstBlock(stop)])
    finally:
        sim.system.close()
    assert sim.loop == "compiled"
    assert res.status == "interrupted" and "stopped by SIGINT" in res.message
    assert 1 < res.steps <= (32 if budget == 0.0 else 1 + fastpath.ROWS), res.steps


def typed_system(tmp_path, with_int64: bool = False):
    """Stair 3.0's Int32 counter into the 16- and 32-bit and UInt8 integer inputs of Feedthrough
    3.0, Dahlquist 3.0's Float64 state into its Float32 input (rounded), a sine on its Float64
    input, a table on its Int8 input (300.7, -3.9, -129.5, 1e10 + 7: int() and the low 8 bits, 44,
    -3, 127, 7) and its Boolean input (0.4, 2.0, -0.7: int() then nonzero); its Int8, Boolean and
    Float32 outputs into Feedthrough 2.0's Integer, Boolean and Real inputs; every typed output
    logged. ``with_int64``: the counter also into Int64_input (left to the Python loop)."""
    refs = reference_fmus()
    links = [("stair.counter", f"ft3.{t}_input") for t in ("UInt8", "Int16", "UInt16", "Int32", "UInt32")]
    links += [
        ("dq.x", "ft3.Float32_continuous_input"),
        ("ft3.Int8_output", "ft2.Int32_input"),
        ("ft3.Boolean_output", "ft2.Boolean_input"),
        ("ft3.Float32_continuous_output", "ft2.Float64_continuous_input"),
    ]
    if with_int64:
        links.append(("stair.counter", "ft3.Int64_input"))
    small_system(
        tmp_path,
        "typed",
        {
            "stair": refs["Stair_3.0"],
            "dq": refs["Dahlquist_3.0"],
            "ft3": refs["Feedthrough_3.0"],
            "ft2": refs["Feedthrough_2.0"],
        },
        links,
    )
    (tmp_path / "drive.csv").write_text(
        "time,ft3.Boolean_input,ft3.Int8_input\n0,0.4,300.7\n1.0,2.0,-3.9\n2.0,-0.7,-129.5\n3.0,0.0,10000000007.0\n"
    )
    typed3 = [f"{t}_output" for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Boolean")]
    (tmp_path / "typed.toml").write_text(
        'system = "typed.ssd"\nstop_time = 4.0\nstep = 0.05\n'
        '[[inputs]]\nfile = "drive.csv"\n'
        '[[events]]\nkind = "sine"\ntarget = "ft3.Float64_continuous_input"\ntime = 0.5\namplitude = 3.0\nfrequency = 0.7\n'
        '[log]\nvariables = { stair = ["counter"], ft3 = '
        + str(typed3 + ["Float32_continuous_output", "Float64_continuous_output"]).replace("'", '"')
        + ', ft2 = ["Int32_output", "Boolean_output", "Float64_continuous_output"] }\n'
    )
    return tmp_path / "typed.toml"


def test_typed_values_of_any_fmu_run_compiled_as_in_the_python_loop(tmp_path):
    """Float32, 8- to 32-bit integers and Booleans of FMI 3.0 and FMI 2.0 Reference FMUs, connected,
    driven by a table and an event, logged: the compiled loop runs (nearly) every point, with the
    Python loop's values bit for bit; the values really move through every type."""
    a, b = run_both(typed_system(tmp_path))
    assert_same(a, b, 0.9)
    rec = b[1].data
    assert (
        list(rec["ft3"]["Int32_output"][::20]) == list(rec["stair"]["counter"][::20])
        and rec["stair"]["counter"][-1] > 3
    )
    assert set(rec["ft3"]["Boolean_output"]) == {0.0, 1.0} and set(rec["ft2"]["Boolean_output"]) == {0.0, 1.0}
    assert list(rec["ft2"]["Int32_output"][[0, 20, 40, 60]]) == [44, -3, 127, 7]  # Int8 held, then FMI 2.0
    f32 = rec["ft3"]["Float32_continuous_output"]
    assert np.all(f32 == f32.astype(np.float32)) and np.any(f32 != 0)


def test_64_bit_integers_stay_in_the_python_loop(tmp_path):
    """An Int64 connection: the run steps in the Python loop, which carries 64-bit integers exactly,
    and the summary says why."""
    cfg = read_run(typed_system(tmp_path, with_int64=True))
    sim = load(cfg, extensions=amb_extensions())
    try:
        sim.run([])
    finally:
        sim.system.close()
    assert sim.loop.startswith("python") and "Int64" in sim.loop, sim.loop


def test_typed_values_recorded_by_the_compiled_loop_as_by_the_python_loop(tmp_path):
    """The typed system recorded to MCAP (cdr: the compiled loop's blocks laid out at once; json:
    point by point) by both loops: the same decoded values of every logged variable."""
    from amb_cosim.orchestrator.engine.readback.readback import read_signals
    from amb_cosim.orchestrator.engine.run import run_config

    run = typed_system(tmp_path)
    for enc in ("cdr", "json"):
        got = {}
        for fast in (False, True):
            cfg = read_run(run)
            cfg.log_encoding = enc
            mcap = tmp_path / f"{enc}_{fast}.mcap"
            summary, _ = run_config(cfg, mcap, extensions=amb_extensions(), warn=None, fast_path=fast)
            assert (summary["loop"] == "compiled") == fast, summary["loop"]
            got[fast] = read_signals(mcap)
        assert got[False].keys() == got[True].keys() == {"/stair", "/ft3", "/ft2"}
        for topic in got[False]:
            assert got[False][topic].keys() == got[True][topic].keys()
            for k in got[False][topic]:
                np.testing.assert_array_equal(got[False][topic][k], got[True][topic][k], err_msg=f"{enc} {topic}.{k}")
        assert list(got[True]["/ft2"]["Int32_output"][[0, 20, 40, 60]]) == [44, -3, 127, 7]
