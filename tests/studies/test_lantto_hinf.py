"""Lantto (1999) Sec 3.2: the worst-frequency H-infinity designs re-synthesized on the Fig 13
layout (Eq 17 rigid, Eq 21 with the first bending mode) against the text, the layout itself
checked with the text's printed controllers, and the Eq 21 design run on the test machine.

The text's numbers are typed in here; the layout check builds Fig 13 from its description with
python-control in the test, not with the code under test.
"""

import json

import numpy as np
import pytest

from amb_cosim import models

from conftest import cli, simulate

LANTTO = models.SHIPPED
HZ = 2 * np.pi
# Eq 17 and the text's gammas: (p_weight [m], gamma, LP f [Hz], LP zeta, kp [A/m], kd [A s/m])
EQ17 = [(800e-6, 7.84, 200, 0.85, 9900, 32), (200e-6, 4.35, 257, 0.79, 14000, 42), (50e-6, 4.22, 398, 0.75, 31000, 68)]


@pytest.fixture(scope="module")
def ours():
    from amb_cosim.orchestrator.studies.lantto_hinf import designs, settings

    return designs(settings(models.machine(LANTTO)))


def text_eq17(f, zeta, kp, kd):
    import control

    w = HZ * f
    return control.tf([w * w], [1, 2 * zeta * w, w * w]) * control.tf([kd, kp], [1])


def fig13_norm(C, p_weight, bending=None):
    """||F_l(P, C)||_inf of Fig 13 as described in Sec 3.2, built here from transfer functions:
    p = R (h_f i + F_max w2) + p_weight w1, i = -C p, z1 = (s + w_f) / (w_f F_max (1e-6 s + 1)) h_f i,
    z2 = p / p_weight; sup over frequency of the largest singular value (a dense grid)."""
    import control

    s = control.tf("s")
    R = 1 / (22.0 * s**2 - 2.1e6)
    if bending:
        m3, d3, k3, v3 = bending
        R = R + v3 / (m3 * s**2 + d3 * s + k3)
    hf, Fmax, wf = 280.0, 1300.0, HZ * 177.0
    Wz1 = (s + wf) / (wf * Fmax * (1e-6 * s + 1))
    S = 1 / (1 + R * hf * C)  # p = S (p_weight w1 + R F_max w2)
    cols = [[-Wz1 * hf * C * S * p_weight, -Wz1 * hf * C * S * R * Fmax], [S, S * R * Fmax / p_weight]]
    w = HZ * np.geomspace(1, 1e4, 4000)
    G = np.array([[[control.evalfr(cols[i][j], 1j * x) for j in range(2)] for i in range(2)] for x in w])
    return float(np.max(np.linalg.svd(G, compute_uv=False)[:, 0]))


@pytest.mark.parametrize("k", range(3))
def test_the_layout_gives_the_texts_gamma_for_its_own_controllers(k):
    """The printed Eq 17 controllers on Fig 13 as described reach the printed gammas (within 3 %:
    the printed coefficients are rounded and their far poles and zeros dropped), and the closed
    loop is stable: the layout reconstructed from the text is the one it used."""
    pw, gamma, f, zeta, kp, kd = EQ17[k]
    import control

    C = text_eq17(f, zeta, kp, kd)
    s = control.tf("s")
    cl = control.feedback(1 / (22.0 * s**2 - 2.1e6), 280.0 * C)
    assert np.max(cl.poles().real) < 0
    assert fig13_norm(C, pw) == pytest.approx(gamma, rel=0.03)


@pytest.mark.parametrize("k", range(3))
def test_eq17_resynthesized(ours, k):
    """gamma within the text's 0.01 tolerance of 7.84 / 4.35 / 4.22; the controller without its far
    poles and zeros is LP(f, zeta) (kp + kd s) with f within 1 %, zeta within 0.01, kp within 1.5 %,
    kd within 2 % of Eq 17; nothing else is left in it."""
    pw, gamma, f, zeta, kp, kd = EQ17[k]
    r = ours[f"p_weight {pw * 1e6:g} um"]
    assert abs(r["gamma"] - gamma) <= 0.01
    fa = r["factors"]
    assert len(fa["pole_pairs"]) == 1 and not fa["zero_pairs"] and not fa["real_poles_hz"]
    ((fl, zl),) = fa["pole_pairs"]
    assert fl == pytest.approx(f, rel=0.01) and abs(zl - zeta) <= 0.01
    assert fa["kp"] == pytest.approx(kp, rel=0.015) and fa["kd"] == pytest.approx(kd, rel=0.02)


def test_eq21_resynthesized(ours):
    """With the first bending mode (Eq 19, m3 = 3.84, k3 = 64.5e6 from Eq C1, v3 = 0.252 * 0.406,
    d3 made slightly unstable): gamma 4.51 within 0.01; LP(442 Hz, 0.66) (29000 + 65 s) times the
    non-minimum-phase all-pass with zeros at 618 Hz, zeta -0.14 and poles at 587 Hz, zeta 0.18
    (frequencies within 1 %, dampings within 0.01, gains within 1 %)."""
    r = ours["Eq 21 (bending)"]
    assert abs(r["gamma"] - 4.51) <= 0.01
    fa = r["factors"]
    (fl, zl), (fp, zp) = fa["pole_pairs"]
    ((fz, zz),) = fa["zero_pairs"]
    assert fl == pytest.approx(442, rel=0.01) and abs(zl - 0.66) <= 0.01
    assert fa["kp"] == pytest.approx(29000, rel=0.01) and fa["kd"] == pytest.approx(65, rel=0.01)
    assert fz == pytest.approx(618, rel=0.01) and abs(zz - (-0.14)) <= 0.01
    assert fp == pytest.approx(587, rel=0.01) and abs(zp - 0.18) <= 0.01
    # on the synthesis model (bending mode unstable) the loop is stable, and the norm within 3 % of
    # 4.51 -- for the printed Eq 21 as for ours (reduced: its pole beyond 10 kHz dropped)
    import control

    bending = (3.84, -2 * 0.002 * np.sqrt(3.84 * 64.5e6), 64.5e6, 0.252 * 0.406)
    s = control.tf("s")
    R = 1 / (22.0 * s**2 - 2.1e6) + bending[3] / (bending[0] * s**2 + bending[1] * s + bending[2])
    wz, wp = HZ * 618, HZ * 587
    printed = (
        text_eq17(442, 0.66, 29000, 65)
        * control.tf([1, 2 * -0.14 * wz, wz**2], [1, 2 * 0.18 * wp, wp**2])
        * (wp / wz) ** 2
    )
    for C in (printed, r["reduced"]):
        assert np.max(control.feedback(R, 280.0 * C).poles().real) < 0
        assert fig13_norm(C, 50e-6, bending) == pytest.approx(4.51, rel=0.03)


@pytest.mark.slow
def test_eq21_on_the_test_machine(tmp_path, fmu_cache, run_file, fmu_dir):
    """`amb-cosim benchmark lantto-hinf`: the Eq 21 FMU on every axis; the co-simulated hammer runs
    at 0.9 / 1.1 x both ends of the analysed gain range decay / grow as the analysis says; and the
    linear hammer at the nominal gain equals the continuous loop of Eq 3 and Eq 8 assembled in
    tests/loop_reference with the exported design within 1 % of the peak -- at a 2.5 us step
    (the controller exported again at that rate): at the machine's 10 us the sampled controller and
    the held actuator force between the FMUs shift the lightly damped bending response by 1.6 %."""
    import control

    from amb_cosim.fmus.packaging.export_controller import carried_design

    from loop_reference import pulse_response

    r = cli("benchmark", "lantto-hinf", "-o", str(tmp_path))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "lantto_hinf.json").read_text())
    assert (tmp_path / "lantto_hinf.png").stat().st_size > 20_000
    lo, hi = res["hammer"]["gain_range"]
    assert 0 < lo < 1 < hi < np.inf
    limits = [x for x in res["hammer"]["runs"] if x["linear"]]
    assert len(limits) == 4
    for x in limits:
        grows = x["status"] == "diverged" or x["growth"] > 1
        assert grows == (not x["analysis_stable"]), x
        assert x["analysis_stable"] == (lo < x["gain"] < hi)
    nominal = next(x for x in res["hammer"]["runs"] if not x["linear"])
    assert nominal["status"] == "ok" and nominal["growth"] < 1
    # the linear hammer at gain 1 against the independent loop
    from amb_cosim.fmus.packaging.export_controller import export_controller

    c = carried_design(res["hammer"]["fmu"])["continuous"]
    K = control.ss(*(np.atleast_2d(np.asarray(c[k], float)) for k in "ABCD"))
    h = 2.5e-6
    fmu = export_controller(
        K,
        tmp_path / "Eq21fast.fmu",
        inputs=[f"y_{c}" for c in ("1x", "2x", "1y", "2y")],
        outputs=[f"i_ref_{c}" for c in ("1x", "2x", "1y", "2y")],
        Ts=h,
        input_unit="m",
        output_unit="A",
    )
    p = run_file(f"""
stop_time = 0.03
step = {h}
start = "rest"
[swap]
controller = "{fmu}"
[parameters.rotor]
g = 0.0
[parameters.actuator]
linear = true
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.0
amplitude = 2500.0
duration = 1e-3
[log]
variables = {{ rotor = ["y_*"] }}
""")
    out, rec = simulate(p, fmu_dir)
    assert out.status == "ok"
    _t, yref = pulse_response(0.0, 2500.0, 1e-3, h, 0.03, controller=-K)
    peak = np.max(np.abs(yref[0]))
    assert peak > 50e-6
    for k, ch in enumerate(["y_1x", "y_2x", "y_1y", "y_2y"]):
        assert np.max(np.abs(rec["rotor"][ch] - yref[k])) < 0.01 * peak, ch
