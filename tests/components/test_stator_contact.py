"""The stator as a hard stop (issue "Where the physics is still off", part 3): the magnets' force
law at a closed gap, the pole contact force, and a large hammer that drives the rotor through its
retainer onto the stator: a clean status and event, the recording finished, no FMU exception;
with the stop's limit switched off the contact is simulated, alike in our pythonfmu and native
FMUs; a retainer soft enough to let the rotor reach the poles is warned about."""

import math

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import Actuator, ActuatorParams
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, cli

ACT = ActuatorParams.from_dict(models.load("lantto", "actuator"))


def test_the_force_law_has_a_limit_at_a_closed_gap():
    """As the effective gap closes the flux saturates: F -> k_m x_s^2 and dF/di -> 0, rising
    monotonically; at and beyond a closed gap that limit, not an exception."""
    a = Actuator(ACT)
    limit = a.k_m * a.x_s**2
    forces = [a.coil_force(3.0, g)[0] for g in (3e-4, 1e-4, 3e-5, 1e-5)]
    assert all(f1 < f2 for f1, f2 in zip(forces, forces[1:])) and forces[-1] == pytest.approx(limit, rel=1e-9)
    assert a.coil_force(3.0, 1e-8)[0] == pytest.approx(limit, rel=1e-15)
    assert a.coil_force(3.0, 1e-8)[1] < 1e-6 * a.coil_force(3.0, 1e-4)[1]
    assert a.coil_force(3.0, 0.0) == (limit, 0.0) == a.coil_force(3.0, -1e-4)
    assert a.coil_force(0.0, 0.0) == (0.0, 0.0)


def test_the_stator_poles_push_back_radially():
    """Beyond the air gap (radially, per end) the poles push back with stiffness x penetration,
    plus damping while the rotor moves into them; the flag is set per end; inside the gap nothing."""
    a = Actuator(ActuatorParams(**{**ACT.__dict__, "stator_stiffness": 1e9, "stator_damping": 1e4}), linear=True)
    assert ACT.air_gap == 0.55e-3
    F, flags = a.stator_contact([0.56e-3, 0.0, 0.0, 0.0], [0.0] * 4)
    assert flags == [1.0, 0.0] and F == pytest.approx([-1e9 * 1e-5, 0.0, 0.0, 0.0], rel=1e-9)
    r = 0.56e-3
    x = y = r / math.sqrt(2)
    F, flags = a.stator_contact([0.0, x, 0.0, y], [0.0, 0.1, 0.0, 0.1])  # end 2, 45 deg, moving outwards
    fn = 1e9 * (r - 0.55e-3) + 1e4 * 0.1 * math.sqrt(2)
    assert flags == [0.0, 1.0] and F == pytest.approx([0.0, -fn / math.sqrt(2), 0.0, -fn / math.sqrt(2)], rel=1e-9)
    F_in, _ = a.stator_contact([0.0, x, 0.0, y], [0.0, -0.1, 0.0, -0.1])  # moving back: no damping pull
    assert F_in[1] == pytest.approx(-1e9 * (r - 0.55e-3) / math.sqrt(2), rel=1e-9)
    assert a.stator_contact([0.54e-3, 0.0, 0.0, 0.0], [1.0] * 4) == ([0.0] * 4, [0.0, 0.0])


def onto_the_stator(tmp_path, limit_off: bool = False, stop: float = 0.2):
    """Fig 33's large hammer (5 N s) at 75 V with a constant inductance and +50 % gain: it diverges
    (as in the thesis) through the 5e7 N/m retainer onto the stator."""
    f = tmp_path / "stator.toml"
    f.write_text(
        f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = {stop}\nstep = 1e-5\nstart = "levitated"\n'
        "[parameters.actuator]\nlinear = false\nV_max = 75.0\nvariable_inductance = false\n"
        "[parameters.controller]\ngain = 1.5\n"
        "[parameters.rotor]\nretainer_stiffness = 5e7\nretainer_damping = 2000.0\nretainer_friction = 0.1\n"
        '[[events]]\nkind = "impulse"\ntarget = "rotor.Fd_1x"\ntime = 0.01\namplitude = 5000.0\nduration = 1e-3\n'
        + ('[limits]\n"actuator.stator_contact_*" = inf\n' if limit_off else "")
    )
    return f


@pytest.mark.slow
@pytest.mark.parametrize("native", [False, True], ids=["pythonfmu", "native"])
def test_a_rotor_driven_onto_the_stator_ends_cleanly(tmp_path, fmu_cache, native):
    """The run stops where the rotor reaches the poles: status diverged with the reason, exit 1,
    the event on /events, the MCAP finished and readable, no exception text from an FMU."""
    out = tmp_path / "stator.mcap"
    r = cli("run", str(onto_the_stator(tmp_path)), "-o", str(out), *(["--native"] if native else []))
    assert r.returncode == 1, r.stderr
    assert (
        "limit reached: actuator.stator_contact_1 = 1 beyond +/-0.5 (the rotor on the stator poles) at t = 0.0616 s"
        in r.stdout
    )
    for bad in ("Traceback", "ValueError", "FMU failure", "closes the magnet air gap"):
        assert bad not in r.stdout + r.stderr
    info = cli("info", str(out))
    assert info.returncode == 0 and "the rotor on the stator poles" in info.stdout
    s = read_signals(out)  # recorded up to the point before the limit, the rotor at the poles
    assert s["/actuator"]["t"][-1] == pytest.approx(0.0616 - 1e-5)
    assert 0.54e-3 < np.max(np.hypot(s["/rotor"]["p_1x"], s["/rotor"]["p_1y"])) < 0.55e-3


@pytest.mark.slow
def test_contact_with_the_stator_simulated_through(tmp_path, fmu_cache):
    """With the stop's limit off the rotor rattles on the poles to the end of the run: the flags
    are set, the 1e9 N/m poles hold it within 20 um of the air gap, and the native FMUs give the
    same run: every port within 1e-9 of its peak up to the first impact; over the whole run the
    rotor within 1e-6 and the actuator within 1e-4 (the impacts amplify rounding, to 1e-10 m after
    about 200 of them, and the amplifier's voltage-limit branch switches on such differences)."""
    from twins import port_peaks

    run = onto_the_stator(tmp_path, limit_off=True)
    a, b = tmp_path / "py.mcap", tmp_path / "native.mcap"
    for f, extra in ((a, []), (b, ["--native"])):
        r = cli("run", str(run), "-o", str(f), "-q", *extra)
        assert r.returncode == 0, r.stderr
    sa, sb = read_signals(a), read_signals(b)
    act, rot = sa["/actuator"], sa["/rotor"]
    assert act["t"][-1] == pytest.approx(0.2)
    assert np.sum(act["stator_contact_1"]) > 50 and np.sum(act["stator_contact_2"]) > 20
    radial = np.hypot(rot["p_1x"], rot["p_1y"])
    assert 0.55e-3 < np.max(radial) < 0.57e-3
    first = int(np.argmax(act["stator_contact_1"] > 0.5))  # the first impact on the poles
    for topic, before, whole in (("/rotor", 1e-9, 1e-6), ("/actuator", 1e-9, 1e-4)):
        peaks = port_peaks(sa[topic])
        for k, v in sa[topic].items():
            if k != "t":
                err = np.abs(v - sb[topic][k]) / max(peaks[k.rsplit("_", 1)[0]], 1e-300)
                assert np.max(err[: first + 1]) <= before and np.max(err) <= whole, (topic, k, np.max(err))


@pytest.mark.slow
def test_a_retainer_too_soft_to_keep_the_rotor_off_the_stator_is_warned(tmp_path, fmu_cache):
    """1e6 N/m: the load capacity (1550 N) would press the rotor 1550 um into the retainer, far
    beyond the 300 um to the air gap: a warning at the start; 5e7 N/m (31 um): none."""
    run = onto_the_stator(tmp_path, stop=0.012)
    for k, warned in (("1e6", True), ("5e7", False)):
        run.write_text(
            run.read_text()
            .replace("retainer_stiffness = 5e7", f"retainer_stiffness = {k}")
            .replace("retainer_stiffness = 1e6", f"retainer_stiffness = {k}")
        )
        r = cli("run", str(run), "-o", str(tmp_path / f"w{k}.mcap"))
        assert r.returncode == 0, r.stderr
        msg = "press the rotor 1550 um into the retainer (static estimate), more than 50% of the 300 um"
        assert (msg in r.stdout + r.stderr) == warned, r.stdout + r.stderr
