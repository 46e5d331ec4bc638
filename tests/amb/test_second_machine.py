"""A second machine, written here into a temporary folder: a rigid spindle rotor of our own
derivation, its own actuator constants and a decentralized PID controller. It is built, run,
analysed and synchronously post-processed through the installed CLI, and its numbers are
checked against a linear model derived by hand below (numpy polynomials, no amb_cosim code).

The rotor: mass m, transverse inertia J_t about the centre of mass, polar inertia J_p; bearings
and sensors at z = -a (end 1) and z = +a (end 2), balancing planes at z = -b and +b. Rigid-body
coordinates per plane q = [x_cg, theta] (translation, tilt): the displacement at z is
x_cg + z theta, so B_b = [[1, 1], [-a, a]] (bearing force -> force, moment), C_S = B_b^T,
B_bal = [[1, 1], [-b, b]], M = diag(m, J_t), K = D = 0, G = diag(0, J_p) (gyroscopic on the tilt).

With sensors at the bearings and the rotor symmetric, translation and tilt decouple into two
SISO loops. Per bearing F = c0 p + h_f0 i_c, i_c = G_b(s) i_ref, G_b = k_cf / (L s + k_cf) (Eq 3),
i_ref = -g C(s) y. Translation: m s^2 x = 2 (c0 - g h_f0 G_b C) x; tilt: J_t s^2 theta =
2 a^2 (c0 - g h_f0 G_b C) theta. Their characteristic polynomials give the closed-loop poles and
the stable range of the common gain g.
"""

import csv
import json
import math

import numpy as np
import pytest

from conftest import cli

m, J_t, J_p, a, b = 10.0, 0.1, 0.02, 0.15, 0.1
i_bias, i_max, V_max, k_cf, L, h_f0, c0 = 2.0, 6.0, 100.0, 100.0, 0.02, 150.0, 5.0e5
kp, ti, kd, td, f_lp, z_lp = 10000.0, 0.2, 9.0, 1e-4, 1500.0, 0.5

MACHINE = {
    "machine.toml": """
name = "spindle"
description = "rigid test spindle (tests/test_second_machine.py)"
[data]
rotor = "rotor.toml"
actuator = "actuator.toml"
controllers = "controllers.toml"
[controller]
design = "pid"
sample_period = 2e-5
[analysis]
max_speed = 300.0
[balance]
from = 50.0
to = 300.0
modes = 2
""",
    "rotor.toml": f"""
name = "rigid spindle"
modes = ["translation", "tilt"]
planes_balancing = ["A", "B"]
M = [{m}, {J_t}]
K = [0.0, 0.0]
D = [0.0, 0.0]
G = [[0.0, 0.0], [0.0, {J_p}]]
B_b = [[1.0, 1.0], [{-a}, {a}]]
B_bal = [[1.0, 1.0], [{-b}, {b}]]
C_S = [[1.0, {-a}], [1.0, {a}]]
gravity_modal_mass = [{m}, 0.0]
retainer_clearance = 200e-6
retainer_radius = 0.02
""",
    "actuator.toml": f"""
[supply]
i_bias = {i_bias}
i_max = {i_max}
V_max = {V_max}
k_cf = {k_cf}
L_dyn0 = {L}
r = 0.5
[linear]
h_f0 = {h_f0}
c0 = {c0}
[nonlinear]
h_f00 = {h_f0}
c00 = {c0}
F_static = 500.0
saturation_order = 8
variable_inductance = false
i_fmax = 4.0
""",
    "controllers.toml": f"""
[pid]
description = "decentralized PID with a second-order low-pass"
structure = "decentralized"
C = [
  {{ kind = "pid", kp = {kp}, ti = {ti}, kd = {kd}, td = {td} }},
  {{ kind = "lowpass2", f = {f_lp}, zeta = {z_lp} }},
]
""",
    "hammer.toml": """
system = "system.ssd"
stop_time = 0.1
step = 2e-5
start = "levitated"
[parameters.actuator]
linear = false
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.01
amplitude = 200.0
duration = 1e-3
[output]
file = "hammer.mcap"
""",
    "unbalance.toml": f"""
system = "system.ssd"
stop_time = 0.6
step = 2e-5
start = "levitated"
[parameters.rotor]
Omega = {2 * math.pi * 100.0!r}
unbalance_A = 1e-4
unbalance_B = 1e-4
[parameters.actuator]
linear = true
[log]
variables = {{ rotor = ["y_*", "beta"], controller = ["i_ref_*"] }}
""",
}


def _ssd() -> str:
    ch = ("1x", "2x", "1y", "2y")
    conns = "".join(
        f'<ssd:Connection startElement="rotor" startConnector="y_{c}" endElement="controller" endConnector="y_{c}"/>'
        f'<ssd:Connection startElement="controller" startConnector="i_ref_{c}" endElement="actuator" endConnector="i_ref_{c}"/>'
        f'<ssd:Connection startElement="rotor" startConnector="p_{c}" endElement="actuator" endConnector="p_{c}"/>'
        f'<ssd:Connection startElement="rotor" startConnector="v_{c}" endElement="actuator" endConnector="v_{c}"/>'
        f'<ssd:Connection startElement="actuator" startConnector="F_{c}" endElement="rotor" endConnector="F_{c}"/>'
        for c in ch
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?><ssd:SystemStructureDescription '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="spindle">'
        '<ssd:System name="spindle"><ssd:Elements>'
        '<ssd:Component name="rotor" source="resources/AmbRotor.fmu"/>'
        '<ssd:Component name="actuator" source="resources/AmbActuator.fmu"/>'
        '<ssd:Component name="controller" source="resources/AmbController.fmu"/>'
        f"</ssd:Elements><ssd:Connections>{conns}</ssd:Connections></ssd:System></ssd:SystemStructureDescription>"
    )


# ---- the hand-derived linear model ------------------------------------------------------
W = 2 * np.pi
P = np.polynomial.polynomial  # coefficients lowest power first


def controller():
    """(num, den) of C(s) = (kp (1 + 1/(ti s)) + kd s/(td s + 1)) w^2/(s^2 + 2 z w s + w^2)."""
    w = W * f_lp
    # kp + kp/(ti s) + kd s/(td s + 1) = [kp ti s (td s + 1) + kp (td s + 1) + kd ti s^2] / [ti s (td s + 1)]
    pid_num = P.polyadd(
        P.polyadd(P.polymul([0.0, kp * ti], [1.0, td]), P.polymul([kp], [1.0, td])), [0.0, 0.0, kd * ti]
    )
    pid_den = P.polymul([0.0, ti], [1.0, td])
    return P.polymul(pid_num, [w * w]), P.polymul(pid_den, [w * w, 2 * z_lp * w, 1.0])


def characteristic(inertia: float, lever2: float, gain: float) -> np.ndarray:
    """inertia s^2 - 2 lever2 c0 + 2 lever2 g h_f0 G_b C = 0, cleared of denominators."""
    cn, cd = controller()
    gb_n, gb_d = [k_cf], [k_cf, L]
    plant = P.polymul([-2 * lever2 * c0, 0.0, inertia], P.polymul(gb_d, cd))
    return P.polyadd(plant, 2 * lever2 * gain * h_f0 * P.polymul(gb_n, cn))


def poles(gain: float = 1.0) -> np.ndarray:
    return np.concatenate([P.polyroots(characteristic(m, 1.0, gain)), P.polyroots(characteristic(J_t, a * a, gain))])


def stable(gain: float) -> bool:
    return bool(np.max(poles(gain).real) < 0)


def gain_edge(inside: float, outside: float) -> float:
    for _ in range(60):
        mid = 0.5 * (inside + outside)
        inside, outside = (mid, outside) if stable(mid) else (inside, mid)
    return 0.5 * (inside + outside)


def test_hand_model_is_sane():
    assert stable(1.0) and not stable(0.2) and not stable(50.0)


# ---- the machine through the installed CLI --------------------------------------------------
@pytest.fixture(scope="module")
def spindle(tmp_path_factory, fmu_cache):
    d = tmp_path_factory.mktemp("spindle")
    for name, text in MACHINE.items():
        (d / name).write_text(text)
    (d / "system.ssd").write_text(_ssd())
    return d


@pytest.mark.slow
def test_second_machine_builds_runs_analyzes_and_syncs(spindle, tmp_path):
    r = cli("build", "--machine", str(spindle))
    assert r.returncode == 0, r.stderr
    built = {l.split()[0] for l in r.stdout.splitlines()}
    assert built == {"AmbRotor", "AmbActuator", "AmbController"}  # no compensator data, no compensator FMU
    assert "spindle-" in r.stdout

    # hammer: levitates under gravity with the nonlinear actuator, is hit, and decays
    r = cli("run", str(spindle / "hammer.toml"), "-o", str(tmp_path / "hammer.mcap"), "-q")
    assert r.returncode == 0, r.stderr
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    rot = read_signals(tmp_path / "hammer.mcap", ["/rotor"])["/rotor"]
    y = rot["y_1x"]
    assert 5e-6 < np.max(np.abs(y)) < 200e-6
    assert np.max(np.abs(y[rot["t"] > 0.09])) < 0.05 * np.max(np.abs(y))
    assert np.max(np.abs(rot["y_1y"][rot["t"] < 0.01])) < 1e-9  # levitated: sensors at zero

    # analysis: closed-loop poles and the gain range against the hand-derived model
    out = tmp_path / "an"
    r = cli("analyze", str(spindle / "hammer.toml"), "-o", str(out), "--json", str(out / "res.json"))
    assert r.returncode == 0, r.stdout + r.stderr
    res = json.loads((out / "res.json").read_text())
    s0 = res["speeds"]["0"]
    ours = np.array([complex(p["real"], p["imag"]) for p in s0["poles"]])
    hand = [p for p in poles() if p.imag > 1.0]
    assert len(hand) >= 2
    for p in hand:  # every oscillating hand-derived pole is in the analysis (x and y planes)
        assert np.min(np.abs(ours - p)) < 1e-6 * abs(p), (p, ours)
    lo, hi = gain_edge(1.0, 0.01), gain_edge(1.0, 100.0)
    glo, ghi = s0["gain_range"]
    assert abs(glo - lo) < 0.01 * lo and abs(ghi - hi) < 0.01 * hi, ((glo, ghi), (lo, hi))
    # the rigid-body nutation of the free rotor at the maximum speed: J_p Omega / J_t
    ff = res["campbell"]["free_free"][-1]
    top = res["campbell"]["speeds"][-1]
    assert any(abs(md["frequency"] - J_p / J_t * top) < 0.01 * J_p / J_t * top for md in ff), (top, ff)
    assert res["reduced"]["v_bending"] == []
    assert (out / "campbell.png").is_file() and not list(out.glob("nyquist_bending_*"))

    # two balancing planes: equal unbalance in A and B excites the translation only
    mc = tmp_path / "unb.mcap"
    r = cli("run", str(spindle / "unbalance.toml"), "-o", str(mc), "-q")
    assert r.returncode == 0, r.stderr
    r = cli("sync", str(mc), "-o", str(tmp_path / "sync.png"), "--csv", str(tmp_path / "sync.csv"))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "sync.csv")))
    last = rows[-1]
    assert abs(float(last["speed_hz"]) - 100.0) < 0.01
    # steady state x = 2 u Omega^2 / (-m Omega^2 - 2 c0 + 2 h_f0 G_b C) at s = j Omega
    s = 1j * W * 100.0
    cn, cd = controller()
    C = P.polyval(s, cn) / P.polyval(s, cd)
    Gb = k_cf / (L * s + k_cf)
    x = 2 * 1e-4 * (W * 100.0) ** 2 / (-m * (W * 100.0) ** 2 - 2 * c0 + 2 * h_f0 * Gb * C)
    for c in ("y_1x", "y_2x", "y_1y", "y_2y"):
        assert abs(float(last[f"{c}_m"]) - abs(x)) < 0.02 * abs(x), (c, last[f"{c}_m"], abs(x))
