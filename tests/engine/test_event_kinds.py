"""The event kinds as defined once (``engine/config/event_kinds.py``): for every kind, the program
of terms over an interval gives the point-by-point value exactly; the square wave's values
against its definition; a square wave through the Lantto loop the same in both stepping loops."""

import math

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.config.event_kinds import EVENT_KINDS, apply_term
from amb_cosim.orchestrator.engine.config.runfile import Event
from amb_cosim.orchestrator.engine.errors import UserError
from amb_cosim.orchestrator.engine.step.events import InputManipulator

from test_fastpath import assert_same, run_both, write

H = 1e-5
EPS = H * 1e-3
WAVES = [
    Event("impulse", "p", "u", 0.001, {"amplitude": 3.0, "duration": 2e-4}),
    Event("step", "p", "u", 0.0015, {"value": -1.0}),
    Event("ramp", "p", "u", 0.002, {"value": 4.0, "duration": 3e-4}),
    Event("sine", "p", "u", 0.0022, {"amplitude": 0.5, "frequency": 1700.0, "phase_deg": 30.0, "until": 0.0031}),
    Event("square", "p", "u", 0.0025, {"amplitude": 2.0, "frequency": 2500.0, "until": 0.0034}),
]


def test_every_input_kind_has_a_waveform_here():
    assert set(EVENT_KINDS) - {"parameter"} == {e.kind for e in WAVES}


@pytest.mark.parametrize("base", [0.0, 0.7])
def test_a_program_over_an_interval_equals_the_points(base):
    """Wherever an interval of points has one program, the program applied at each point gives
    the point-by-point value to the bit (the compiled loop runs the program)."""
    points = InputManipulator(WAVES, EPS)
    blocks = InputManipulator(WAVES, EPS)
    ts = [k * H for k in range(400)]
    expect = [points(t, base) for t in ts]
    checked = 0
    for i in range(0, 400, 7):
        for j in (i, i + 1, i + 6, i + 40):
            if j >= 400:
                continue
            blocks(ts[i], base)  # the block's first point is evaluated (a ramp takes its start)
            prog = blocks.terms_over(ts[i], ts[j])
            if prog is None:
                continue
            for k in range(i, j + 1):
                v = base
                for term in prog:
                    v = apply_term(term, v, ts[k])
                assert v == expect[k], (i, j, k)
                checked += 1
    assert checked > 500


def test_the_square_wave_is_plus_then_minus_each_period():
    sq = InputManipulator(
        [Event("square", "p", "u", 0.001, {"amplitude": 2.0, "frequency": 1000.0, "until": 0.003})], EPS
    )
    assert sq(0.0009, 1.0) == 1.0  # before its time
    assert sq(0.001, 1.0) == sq(0.00149, 1.0) == 3.0  # first half of the period: + amplitude
    assert sq(0.0015, 1.0) == sq(0.00199, 1.0) == -1.0  # second half: - amplitude
    assert sq(0.002, 1.0) == 3.0 and sq(0.0025, 1.0) == -1.0
    assert sq(0.003, 1.0) == 1.0  # until
    assert sq.next_change(0.0012) == pytest.approx(0.0015 - EPS, abs=1e-15)
    assert sq.terms_over(0.0011, 0.0014) == [("add", 2.0)] and sq.terms_over(0.0014, 0.0016) is None


def test_a_square_wave_must_have_a_positive_frequency(tmp_path):
    from amb_cosim.orchestrator.engine.config.runfile import read_run

    f = write(
        tmp_path,
        'stop_time = 0.01\n[[events]]\nkind = "square"\ntarget = "rotor.Fd_1x"\ntime = 0.001\n'
        "amplitude = 1.0\nfrequency = 0.0\n",
    )
    with pytest.raises(UserError, match="frequency"):
        read_run(f)


def test_a_square_wave_is_the_same_in_both_loops(tmp_path, fmu_cache):
    """A 500 Hz, 200 N square wave on the rotor for 6 ms, then a sine: the compiled loop takes
    every half period as a block; the recordings are the same bit for bit."""
    f = write(
        tmp_path,
        'stop_time = 0.012\nstep = 1e-5\nstart = "levitated"\n'
        '[[events]]\nkind = "square"\ntarget = "rotor.Fd_1x"\ntime = 0.002\namplitude = 200.0\n'
        "frequency = 500.0\nuntil = 0.008\n"
        '[[events]]\nkind = "sine"\ntarget = "rotor.Fd_1x"\ntime = 0.009\namplitude = 50.0\n'
        "frequency = 700.0\n",
    )
    a, b = run_both(f, native=True)
    assert a[0].status == "ok" and a[0].steps == 1200
    assert_same(a, b, 0.9)
    y = b[1]["rotor"]["y_1x"]
    assert np.max(np.abs(y - y[0])) > 1e-7 and math.isfinite(float(np.max(np.abs(y))))
