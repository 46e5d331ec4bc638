"""Linear mode end to end: the three FMUs co-simulated against python-control's answer."""

import numpy as np
import pytest

from conftest import simulate
from loop_reference import pulse_response

HZ = 2 * np.pi


IMPULSE = """[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.0
amplitude = {amplitude}
duration = 1e-3"""


def cosim(
    run_file,
    fmu_dir,
    omega=0.0,
    gain=1.0,
    stop=0.1,
    every=1,
    amplitude=2500.0,
    rotor="",
    actuator="",
    native=False,
    drive=IMPULSE,
    files: dict | None = None,
):
    """The linear loop from rest driven by ``drive`` (run-file text: by default the 1 ms
    rectangular pulse of ``amplitude`` on rotor.Fd_1x); ``files``: {name: text} beside the run file."""
    p = run_file(f"""
native = {str(native).lower()}
start_time = 0.0
stop_time = {stop}
step = 1e-5
start = "rest"
[parameters.rotor]
g = 0.0
Omega = {omega}
{rotor}
[parameters.actuator]
linear = true
{actuator}
[parameters.controller]
gain = {gain}
Ts = 1e-5
{drive.format(amplitude=amplitude)}
[log]
every = {every}
variables = {{ rotor = ["y_*"] }}
""")
    for name, text in (files or {}).items():
        (p.parent / name).write_text(text)
    return simulate(p, fmu_dir)


def within_1_percent_of_peak(rec, yref, peak) -> None:
    """Every sensor signal of the co-simulation within 1 % of ``peak`` of python-control's."""
    for k, ch in enumerate(["y_1x", "y_2x", "y_1y", "y_2y"]):
        err = np.max(np.abs(rec["rotor"][ch] - yref[k]))
        assert err < 0.01 * peak, f"{ch}: max deviation {err:.3g} m vs 1 % of peak {peak:.3g} m"


@pytest.mark.parametrize("speed_hz", [0.0, 540.0])
def test_impulse_response_matches_python_control(run_file, fmu_dir, speed_hz):
    res, rec = cosim(run_file, fmu_dir, omega=speed_hz * HZ)
    assert res.status == "ok"
    t, yref = pulse_response(speed_hz * HZ, 2500.0, 1e-3, 1e-5, 0.1)
    assert np.allclose(rec.t, t)
    peak = np.max(np.abs(yref[0]))
    assert peak > 50e-6  # a real transient, tens of micrometres
    within_1_percent_of_peak(rec, yref, peak)
    if speed_hz:
        # the gyroscopic coupling really is there: the y channels move at speed
        assert np.max(np.abs(rec["rotor"]["y_1y"])) > 0.01 * peak


def test_the_half_sine_hammer_table_drives_the_loop_as_python_control_predicts(run_file, fmu_dir):
    """The shipped half-sine hammer (a CSV table on rotor.Fd_1x, 2.5 N s in 1 ms, shifted to
    t = 0) through the linear loop equals python-control's loop driven by the same force,
    linearly interpolated between the table's rows, within 1 % of the peak (as the rectangle)."""
    from amb_cosim.models import SHIPPED

    rows = [line.split(",") for line in (SHIPPED / "hammer_halfsine.csv").read_text().split()[1:]]
    t_tab = np.array([float(a) for a, _ in rows]) - 0.01
    f_tab = np.array([float(b) for _, b in rows])
    table = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(t_tab[1:], f_tab[1:]))  # from 0 s
    res, rec = cosim(
        run_file,
        fmu_dir,
        drive='[[inputs]]\nfile = "force.csv"',
        files={"force.csv": "time,rotor.Fd_1x\n" + table + "\n"},
    )
    assert res.status == "ok"
    _, yref = pulse_response(0.0, 0.0, 0.0, 1e-5, 0.1, force=lambda x: np.interp(x, t_tab[1:], f_tab[1:]))
    peak = np.max(np.abs(yref[0]))
    assert peak > 50e-6 and f_tab.max() == pytest.approx(2.5 * np.pi / 2e-3, rel=1e-4)
    within_1_percent_of_peak(rec, yref, peak)


#: a point of the Sec 3.3 uncertainty set (Appendix A, Fig A4): current-stiffness factors (the
#: diagonal of K_in), x-y coupling 8 % (its (1,3), (2,4) elements), a 5 deg eddy-current lag at 100 Hz,
#: sensor sensitivities 0.92 at the 1-end and 1.07 at the 2-end (K_out, x = y per end)
FACTORS, COUPLING, LAG_DEG, LAG_HZ, SENSOR = (0.6, 1.4, 0.8, 1.25), 0.08, 5.0, 100.0, (0.92, 1.07, 0.92, 1.07)


def uncertain_point():
    """The run-file tables of that point, and the same point as the reference's uncertainty."""
    chans = ("1x", "2x", "1y", "2y")
    rotor = "\n".join(f"sensor_gain_{c} = {g}" for c, g in zip(chans, SENSOR))
    actuator = "\n".join(
        [f"force_factor_{c} = {f}" for c, f in zip(chans, FACTORS)]
        + [f"xy_coupling = {COUPLING}", f"eddy_lag_deg = {LAG_DEG}", f"eddy_lag_frequency = {LAG_HZ}"]
    )
    X = np.eye(4)
    X[0, 2] = X[2, 0] = X[1, 3] = X[3, 1] = COUPLING  # force of 1y adds to 1x and back, per end
    ref = {"K_in": X @ np.diag(FACTORS), "lag_tau": np.tan(np.radians(LAG_DEG)) / (HZ * LAG_HZ), "K_out": SENSOR}
    return rotor, actuator, ref


@pytest.mark.parametrize("native", [False, True], ids=["pythonfmu", "native"])
def test_uncertain_point_matches_python_control(run_file, fmu_dir, native):
    """The uncertain input and output gains of Sec 3.3 as FMU parameters (actuator force factors,
    x-y coupling, eddy-current lag; rotor sensor gains): the co-simulation at 540 Hz equals the
    independently assembled python-control loop with the same K_in, lag and K_out."""
    rotor, actuator, ref = uncertain_point()
    res, rec = cosim(run_file, fmu_dir, omega=540.0 * HZ, rotor=rotor, actuator=actuator, native=native)
    assert res.status == "ok"
    _, yref = pulse_response(540.0 * HZ, 2500.0, 1e-3, 1e-5, 0.1, uncertainty=ref)
    _, ynom = pulse_response(540.0 * HZ, 2500.0, 1e-3, 1e-5, 0.1)
    peak = np.max(np.abs(yref[0]))
    within_1_percent_of_peak(rec, yref, peak)
    # and the point is really another loop than the nominal one (> 10 x the tolerance apart)
    assert np.max(np.abs(yref - ynom)) > 0.1 * peak


def test_uncertain_point_poles_match_python_control(fmu_dir):
    """The analysis' closed loop at that point (LinearLoop with the actuator's K_act and lag and the
    sensor gains) has the independent reference's poles."""
    from amb_cosim import models
    from amb_cosim.components.actuator import ActuatorParams
    from amb_cosim.components.analysis.loop import LinearLoop
    from amb_cosim.components.controllers.position import ControllerDesign
    from amb_cosim.components.rotor import RotorModel

    from loop_reference import closed_loop

    _, _, ref = uncertain_point()
    act = ActuatorParams.from_dict(models.load("lantto", "actuator"))
    act = ActuatorParams(
        **{
            **act.__dict__,
            "force_factor": FACTORS,
            "xy_coupling": COUPLING,
            "eddy_lag_deg": LAG_DEG,
            "eddy_lag_frequency": LAG_HZ,
        }
    )
    loop = LinearLoop(
        RotorModel.from_dict(models.load("lantto", "rotor")),
        act,
        ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]),
        sensor_gain=SENSOR,
    )
    om = 540.0 * HZ
    ours = np.sort_complex(loop.poles(om))
    theirs = np.sort_complex(control_poles(closed_loop(om, uncertainty=ref)))
    assert len(ours) == len(theirs)
    # compare the least damped half: the well-damped far poles of the filters are ill-conditioned
    slow = np.argsort(np.abs(ours))[: len(ours) // 2]
    for p in ours[slow]:
        d = np.min(np.abs(theirs - p))
        assert d < 1e-6 * max(abs(p), 1.0), f"pole {p:.6g}: nearest reference pole {d:.3g} away"


def control_poles(sys):
    return np.linalg.eigvals(sys.A)


def envelope(rec, t0, t1):
    y = rec["rotor"]["y_1x"]
    m = (rec.t >= t0) & (rec.t < t1)
    return np.max(np.abs(y[m]))


@pytest.mark.slow
@pytest.mark.parametrize("gain,stable", [(0.45, True), (2.5, True), (0.30, False), (3.4, False)])
def test_gain_margins_in_cosimulation(run_file, fmu_dir, gain, stable):
    """Seed: Eq 34 tolerates a common gain factor of about 0.38 ... 2.6 (Sec 3.4, Fig 30)."""
    res, rec = cosim(run_file, fmu_dir, gain=gain, stop=0.6, every=10, amplitude=500.0)
    if stable:
        assert res.status == "ok"
        first, last = envelope(rec, 0.0, 0.1), envelope(rec, 0.5, 0.6)
        assert last < 0.1 * first, f"gain {gain}: not decaying ({first:.3g} -> {last:.3g} m)"
    else:
        grew = res.status == "diverged" or envelope(rec, 0.5, 0.6) > 10 * envelope(rec, 0.0, 0.1)
        assert grew, f"gain {gain}: expected divergence"


@pytest.mark.slow
def test_analysis_gain_limit_holds_in_cosimulation(run_file, fmu_dir):
    """Two worlds, one model: just inside the analysed upper gain limit the co-simulation decays,
    just outside it diverges."""
    from amb_cosim import models
    from amb_cosim.components.actuator import ActuatorParams
    from amb_cosim.components.analysis.loop import LinearLoop
    from amb_cosim.components.analysis.margins import gain_range
    from amb_cosim.components.controllers.position import ControllerDesign
    from amb_cosim.components.rotor import RotorModel

    loop = LinearLoop(
        RotorModel.from_dict(models.load("lantto", "rotor")),
        ActuatorParams.from_dict(models.load("lantto", "actuator")),
        ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"]),
    )
    _, hi = gain_range(loop, 0.0)
    res_in, rec_in = cosim(run_file, fmu_dir, gain=0.9 * hi, stop=0.6, every=10, amplitude=500.0)
    res_out, rec_out = cosim(run_file, fmu_dir, gain=1.1 * hi, stop=0.6, every=10, amplitude=500.0)
    assert res_in.status == "ok" and envelope(rec_in, 0.5, 0.6) < envelope(rec_in, 0.0, 0.1)
    assert res_out.status == "diverged" or envelope(rec_out, 0.5, 0.6) > 10 * envelope(rec_out, 0.0, 0.1)
