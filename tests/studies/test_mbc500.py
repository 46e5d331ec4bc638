"""The MBC500 (Kim, Jung, Yang 2000) as a second machine folder: the voltage-input 12-state model
of Eq 15-18 against the paper's own numbers, and the printed state feedback, which does not
stabilize that model."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.voltage_amb import VoltageAmbModel

#: (on one worker: its tests share the LMI design)
pytestmark = pytest.mark.xdist_group("mbc500")

MBC500 = models.DATA / "mbc500"


@pytest.fixture(scope="module")
def plant():
    return VoltageAmbModel.from_dict(models.machine(MBC500).load("plant"))


def test_open_loop_poles_of_the_nominal_model(plant):
    """Unstable pairs at about 182, 357, 2002 and 3911 1/s (horizontal and vertical translation and
    tilt: sqrt(2 k_s / M), sqrt(2 l^2 k_s / J_y) with k_s = 2 (F_1 + F_2) / W), and the coils' -R/L."""
    A, _, _ = plant.state_space(0.0)
    ev = np.linalg.eigvals(A)
    unstable = np.sort(ev[ev.real > 1e-6].real)
    np.testing.assert_allclose(unstable, [182.4, 356.5, 2001.8, 3911.4], atol=0.1)
    for p in unstable:  # each in a +/- pair
        assert np.min(np.abs(ev + p)) < 1e-6 * p
    assert np.sum(np.abs(ev + plant.R / plant.L) < 1e-6) == 4
    ks = 2 / plant.W * (plant.F["l1"] + plant.F["l2"])
    assert math.isclose(unstable[1], math.sqrt(2 * ks / plant.M), rel_tol=1e-9)


def test_the_bias_point_carries_the_rotor_and_follows_the_force_law(plant):
    """2 (F_1 - F_2) = 2.576 N against M g = 2.579 N; k (I/W)^2 = F with k = 0.28e-6 (Table 1's
    0.28e-7 would give a tenth of the printed forces)."""
    assert math.isclose(plant.levitation_force(), plant.M * 9.81, rel_tol=2e-3)
    law = plant.bias_force_from_law()
    for m, f in plant.F.items():
        assert math.isclose(law[m], f, rel_tol=1e-3), (m, law[m], f)


def test_gyroscopic_coupling_moves_only_the_tilt_poles(plant):
    """Eq 15's A_2 (omega_x J_x/J_y in both entries, 33 rad/s at 10,000 1/min) couples the vertical
    and horizontal tilt: at 10,000 1/min their unstable poles move 0.1-0.2 1/s towards each other
    (3911.37 -> 3911.18, 2001.83 -> 2001.93), the translations stay where they are."""

    def unstable(rpm):
        ev = np.linalg.eigvals(plant.state_space(rpm * 2 * math.pi / 60)[0])
        return np.sort(ev[ev.real > 1e-6].real)

    at_rest, fast = unstable(0.0), unstable(10000.0)
    np.testing.assert_allclose(fast[:2], at_rest[:2], rtol=1e-10)
    assert 0.05 < fast[2] - at_rest[2] < 0.5 and 0.05 < at_rest[3] - fast[3] < 0.5


def test_the_printed_gains_do_not_stabilize_the_model(plant):
    """u = F x + G v (Eq 21, 25) with the printed F (4 x 12) and G (4 x 4) on the servo of Eq 20:
    the closed loop has a real pole at +2870 1/s and a pair at +56 +/- 144j 1/s (nominal R, M, at rest)."""
    g = tomllib.loads((MBC500 / "printed_gains.toml").read_text())
    K = np.hstack([np.array(g["F"]), np.array(g["G"])])
    A, B = plant.servo(0.0)
    ev = np.linalg.eigvals(A + B @ K)
    ev = ev[np.argsort(-ev.real)]
    assert abs(ev[0].real - 2870.1) < 1.0 and abs(ev[0].imag) < 1e-6
    assert abs(ev[1].real - 56.0) < 0.5 and abs(abs(ev[1].imag) - 144.3) < 0.5
    for sign in (1, -1):  # nor with the opposite sign convention
        assert np.max(np.linalg.eigvals(A + sign * B @ K).real) > 0


def test_the_machine_folder_holds_table_2_and_3():
    m = models.machine(MBC500)
    assert m.section("uncertainty")["R"] == [1.43, 2.97] and m.section("uncertainty")["M"] == [0.14454, 0.38106]
    assert m.section("cases")["case_2"] == [5000.0, 2.20, 0.2629]


@pytest.fixture(scope="module")
def design(plant):
    from amb_cosim.components.voltage_amb import robust_servo_design

    m = models.machine(MBC500)
    return robust_servo_design(plant, m.section("uncertainty"), m.section("lmi"), m.load("plant")["amplifier"]["V_max"])


def test_the_lmi_design_is_stable_at_every_vertex_within_its_gamma(plant, design):
    """One common Lyapunov matrix over the 8 vertices (speed 0/10,000 1/min, R 1.43/2.97 Ohm,
    M 0.14454/0.38106 kg): every closed loop decays faster than alpha = 8 1/s, and its w -> e
    peak (frequency sweep) stays below the certified gamma."""
    import control

    from amb_cosim.components.voltage_amb import polytope

    verts = polytope(plant, models.machine(MBC500).section("uncertainty"))
    assert len(verts) == 8 and 1.0 < design.gamma < 1e3
    Bw = np.vstack([np.zeros((12, 4)), -np.eye(4)])
    Cz = -np.hstack([np.eye(4), np.zeros((4, 12))])
    w = np.logspace(-1, 5, 300)
    for A, B in verts:
        Acl = A + B @ design.K
        assert np.max(np.linalg.eigvals(Acl).real) < -design.alpha
        G = control.ss(Acl, Bw, Cz, -np.eye(4))
        peak = max(np.linalg.norm(G(1j * wi), 2) for wi in w)
        assert 1.0 <= peak < design.gamma, peak


def test_the_lmi_design_levitates_within_half_a_second_inside_the_voltage_limit(plant, design):
    """Fig 5 in the linear model at every vertex: both vertical gaps 0.25 mm off centre at t = 0,
    every gap within 2 % of that after 0.5 s, every coil voltage within the amplifier's 24 V."""
    import control

    from amb_cosim.components.voltage_amb import polytope

    x0 = np.zeros(16)
    x0[:2] = 2.5e-4
    t = np.linspace(0.0, 1.0, 4001)
    for A, B in polytope(plant, models.machine(MBC500).section("uncertainty")):
        sys = control.ss(A + B @ design.K, np.zeros((16, 1)), np.vstack([np.eye(4, 16), design.K]), 0)
        out = control.initial_response(sys, t, x0).outputs
        gaps, volts = out[:4], out[4:]
        assert np.max(np.abs(gaps[:, t >= 0.5])) < 0.02 * 2.5e-4
        assert np.max(np.abs(volts)) <= 24.0


# ---- the machine in co-simulation: Table 3 through the CLI ----------------------------------

CORNERS = {
    "nominal": {},
    "R-M-": {"R": 1.43, "M": 0.14454},
    "R-M+": {"R": 1.43, "M": 0.38106},
    "R+M-": {"R": 2.97, "M": 0.14454},
    "R+M+": {"R": 2.97, "M": 0.38106},
}
# Table 3's cases (speed [1/min], R, M), spinning
CORNERS.update(
    {
        name: {"Omega": rpm * 2 * math.pi / 60, "R": R, "M": M}
        for name, (rpm, R, M) in models.machine(MBC500).section("cases").items()
    }
)


def shipped_run(tmp_path, name: str, plant: dict, earlier: float = 0.0) -> "Path":
    """The shipped run file ``name`` with [parameters.plant] values added (system by absolute path);
    ``earlier`` [s]: its events and its end that much earlier (a run from rest at the centre is
    at rest until its first event)."""
    import tomli_w

    doc = tomllib.loads((MBC500 / name).read_text())
    doc["system"] = (MBC500 / doc["system"]).as_posix()
    doc.setdefault("parameters", {}).setdefault("plant", {}).update(plant)
    if earlier:
        assert doc["start"] == "rest" and all(e["time"] >= earlier for e in doc["events"])
        doc["stop_time"] -= earlier
        for e in doc["events"]:
            e["time"] -= earlier
    p = tmp_path / f"{name[:-5]}_{len(list(tmp_path.iterdir()))}.toml"
    p.write_text(tomli_w.dumps(doc))
    return p


def recorded(tmp_path, run) -> dict:
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    from conftest import cli

    out = run.with_suffix(".mcap")
    r = cli("run", str(run), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    return read_signals(out)


@pytest.mark.slow
@pytest.mark.parametrize("corner", list(CORNERS))
def test_table_3_cases_settle_within_half_a_second(tmp_path, corner, fmu_cache):
    """Levitation from 0.25 mm (Fig 5), a 0.1 mm vertical reference step at 2 s (Fig 6) and a 0.1 mm
    output disturbance at 2 s (Fig 7), at nominal R, M, at the four (R, M) corners of Table 2 and
    in the three spinning cases of Table 3 (0, 5000, 10,000 1/min):
    within 2 % of the step after 0.5 s, zero steady-state error, coil voltages within 24 V. (The
    step and the disturbance 1.8 s earlier than the shipped runs have them, at 0.2 s, each run
    ending 1 s after it as the shipped one does.)"""
    ps = CORNERS[corner]
    lev = recorded(tmp_path, shipped_run(tmp_path, "levitation.toml", ps))
    t, g = lev["/plant"]["t"], lev["/plant"]
    late = t >= 0.5
    assert max(np.max(np.abs(g[f"g_{a}"][late])) for a in ("l1", "r1", "l3", "r3")) < 0.02 * 2.5e-4
    for run, axis, target in (("reference_step.toml", "y_l1", 1e-4), ("disturbance.toml", "y_l1", 0.0)):
        s = recorded(tmp_path, shipped_run(tmp_path, run, ps, earlier=1.8))
        t, y = s["/plant"]["t"], s["/plant"]
        assert t[-1] == pytest.approx(1.2)
        after = t >= 0.7
        assert np.max(np.abs(y[axis][after] - target)) < 0.02 * 1e-4, (run, corner)
        assert np.max(np.abs(y["y_l3"][after])) < 0.02 * 1e-4
        assert abs(y[axis][-1] - target) < 1e-8  # the integrator: no offset
        for sig in (s, lev):
            assert max(np.max(np.abs(sig["/servo"][f"e_{a}"])) for a in ("l1", "r1", "l3", "r3")) <= 24.0
            assert max(np.max(sig["/plant"][f"sat_{a}"]) for a in ("l1", "r1", "l3", "r3")) == 0.0


@pytest.mark.slow
def test_the_levitation_equals_the_linear_sampled_loop(tmp_path, plant, fmu_cache):
    """The co-simulated levitation against python-control's own simulation of the sampled loop
    (plant by ZOH at 0.1 ms, the servo integrator by ZOH, u = F x + G v), built from the model."""
    import control

    from amb_cosim.components.controllers.lti import integral_state_feedback

    servo = models.machine(MBC500).load("servo")
    Ts = servo["Ts"]
    sig = recorded(tmp_path, shipped_run(tmp_path, "levitation.toml", {}))
    A, B, C = plant.state_space(0.0)
    Pd = control.sample_system(control.ss(A, B, np.eye(12), 0), Ts, method="zoh")
    Ac, Bc, Cc, Dc = integral_state_feedback(servo["F"], servo["G"])
    Sd = control.sample_system(control.ss(Ac, Bc, Cc, Dc), Ts, method="zoh")
    Mx = np.vstack([np.eye(12), C, np.zeros((4, 12))])  # controller inputs [x, y, r = 0]
    Acl = np.block([[Pd.A + Pd.B @ Sd.D @ Mx, Pd.B @ Sd.C], [Sd.B @ Mx, Sd.A]])
    x0 = np.zeros(16)
    x0[:2] = 2.5e-4
    n = sig["/plant"]["t"].size
    ref = control.initial_response(control.ss(Acl, np.zeros((16, 1)), np.eye(4, 16), 0, Ts), np.arange(n) * Ts, x0)
    got = np.array([sig["/plant"][f"g_{a}"] for a in ("l1", "r1", "l3", "r3")])
    assert np.max(np.abs(got - ref.outputs)) < 1e-9 * 2.5e-4


def test_design_servo_refuses_a_machine_without_the_settings(tmp_path):
    from conftest import cli

    r = cli("design-servo", "--machine", str(models.SHIPPED), "-o", str(tmp_path / "s.toml"))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "has no plant data" in r.stderr, r.stderr
