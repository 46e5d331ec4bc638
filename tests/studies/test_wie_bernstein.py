"""The Wie-Bernstein benchmark (Resnik 1991, Ch 3): the text's inner loops against its tables,
our two-loop H-infinity controller over 0.5 <= k <= 2, and the chain design -> controller FMU ->
co-simulation -> MCAP against the linear closed-loop prediction.

Every reference here is the text's (the tables typed in below, with the slips the issue names
corrected) or derived in the test from the text's own equations (Sec 3.1, the plant; Fig 3.3,
the loop), never read back from the code under test.
"""

import json

import numpy as np
import pytest
from scipy.signal import cont2discrete

from amb_cosim import models

from conftest import cli

WB = models.DATA / "wie_bernstein"

# Tables 3.1, 3.2, 3.3, 3.6: the closed-loop poles of T_inner in the upper half plane (and the
# real ones), per k. Table 3.1's "473 -/+ 0.6716j" and "5616 -/+ 8.569j" read -0.473, -0.5616.
TABLES = {
    "a4": {
        0.5: [0, -0.473 + 0.6716j, -29.62, -100.2 + 68.99j, -168.9],
        1.0: [0, -1.163, -1.971, -14.29, -100.3 + 82j, -182],
        2.0: [0, -0.702, -0.5616 + 8.569j, -100.4 + 97.45j, -197.4],
    },
    "a3": {
        0.5: [0, -0.3613 + 0.62j, -79.35, -110 + 15.52j],
        1.0: [0, -0.739 + 0.7123j, -73.28, -112.6 + 19.25j],
        2.0: [0, -1.111, -1.993, -64.94, -116 + 23.79j],
    },
    "design_a": {
        0.5: [0, -0.9033, -3.584, -12.07, -43.86 + 18.42j, -62.39],
        1.0: [0, -0.7411, -5.65 + 7.73j, -44.58 + 22.22j, -65.47],
        2.0: [0, -0.6939, -2.94 + 12.55j, -45.49 + 26.5j, -69.12],
    },
    "design_b": {
        0.5: [-0.3879, -0.7622 + 0.5303j, -2.394, -12.07, -43.87 + 18.63j, -62.56],
        1.0: [-0.3703, -0.539 + 0.4908j, -5.179 + 7.641j, -44.59 + 22.46j, -65.67],
        2.0: [-0.3637, -0.4919 + 0.4818j, -2.47 + 12.59j, -45.51 + 26.78j, -69.36],
    },
}
# Tables 3.4 and 3.7: gain margin, phase margin [deg] of G K_inner
MARGINS = {
    "design_a": {0.5: (7.70, 65.64), 1.0: (3.83, 53.0), 2.0: (1.90, 29.1)},
    "design_b": {0.5: (6.97, 53.5), 1.0: (3.47, 45.8), 2.0: (1.72, 23.7)},
}


def text_plant(k, m1=1.0, m2=1.0):
    """Sec 3.1's state-space form: x = [x1, x2, x1', x2'], inputs [u, w], output y = z = x2."""
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, 0, 0], [k / m2, -k / m2, 0, 0]])
    B = np.array([[0, 0], [0, 0], [1 / m1, 0], [0, 1 / m2]])
    C = np.array([[0.0, 1, 0, 0]])
    return A, B, C


def loop_matrices(k, K):
    """Fig 3.3 with r = 0: u = K y (K carries the minus sign); returns (A_cl, B_w, C [z; u])."""
    A, B, C = text_plant(k)
    Ak, Bk, Ck, Dk = (np.atleast_2d(np.asarray(M, float)) for M in (K.A, K.B, K.C, K.D))
    Acl = np.block([[A + B[:, :1] @ Dk @ C, B[:, :1] @ Ck], [Bk @ C, Ak]])
    Bw = np.vstack([B[:, 1:], np.zeros((Ak.shape[0], 1))])
    Cz = np.hstack([C, np.zeros((1, Ak.shape[0]))])
    Cu = np.hstack([Dk @ C, Ck])
    return Acl, Bw, np.vstack([Cz, Cu])


@pytest.fixture(scope="module")
def wb():
    return models.machine(WB)


@pytest.fixture(scope="module")
def controller(wb):
    import control

    from amb_cosim.fmus.packaging.export_controller import read_design

    return control.ss(read_design(wb.files["design"]))


@pytest.mark.parametrize("name", sorted(TABLES))
def test_inner_loops_reproduce_the_tables(wb, name):
    """Poles of T_inner = G / (1 + G K_inner) at k = 0.5, 1, 2 equal the printed ones to their
    4 digits (relative 2e-3, or 2e-3 absolute near 0); the double poles at 0 of Design A's
    tables come from its s^2."""
    from amb_cosim.orchestrator.studies.wie_bernstein import inner_loop_tables

    ours = inner_loop_tables(wb)[name]
    for k, printed in TABLES[name].items():
        got = [p for p in ours[k]["poles"] if p.imag >= -1e-9]
        got_unique = []
        for p in got:
            if not any(abs(p - q) < 1e-6 for q in got_unique):
                got_unique.append(p)
        assert len(got_unique) == len(printed), (name, k, got_unique)
        for p in printed:
            assert min(abs(p - q) for q in got_unique) <= 2e-3 * max(abs(p), 1.0), (name, k, p, got_unique)
    for k, (gm, pm) in MARGINS.get(name, {}).items():
        assert ours[k]["gain_margin"] == pytest.approx(gm, rel=6e-3), (name, k)
        assert ours[k]["phase_margin_deg"] == pytest.approx(pm, abs=0.1), (name, k)


def test_table_3_1_needs_the_minus_sign(wb):
    """Without the overall minus sign (as printed) the 4th-order compensator gives none of Table
    3.1's poles: an unstable pair instead of -0.473 +/- 0.6716j at k = 0.5."""
    import control

    d = wb.section("inner_loops")["a4"]
    from amb_cosim.components.controllers.mixed_sensitivity import factored_tf

    K = factored_tf(-d["gain"], d["num"], d["den"])
    A, B, C = text_plant(0.5)
    G = control.tf(control.ss(A, B[:, :1], C, 0))
    poles = control.feedback(G, K).poles()
    assert np.max(poles.real) > 0.1
    assert min(abs(poles - (-0.473 + 0.6716j))) > 0.3


def test_our_controller_is_stable_over_the_uncertainty_and_settles(wb, controller):
    """The two-loop controller of design.toml stabilizes the text's plant for every k on a fine
    grid over 0.5 <= k <= 2 (and beyond, 0.25 <= k <= 3.3), and z of the nominal unit impulse
    response stays within |z| < 0.1 from 15 s on (Design 1 (ii)); here it does so within 2 s."""
    for k in np.linspace(0.25, 3.3, 62):
        Acl, _, _ = loop_matrices(k, controller)
        assert np.max(np.linalg.eigvals(Acl).real) < -1e-3, k
    Acl, Bw, C = loop_matrices(1.0, controller)
    t = np.arange(0, 30, 1e-3)
    Ad, _, Cd, _, _ = cont2discrete((Acl, Bw, C, np.zeros((2, 1))), 1e-3, method="zoh")
    x, z = Bw[:, 0].copy(), []  # an ideal unit impulse: the state jumps by B_w
    for _ in t:
        z.append((Cd @ x)[0])
        x = Ad @ x
    z = np.abs(np.array(z))
    assert np.max(z[t >= 15.0]) < 0.1 and np.max(z[t >= 2.0]) < 0.1
    assert np.max(z) > 0.1  # it was outside the band once: the test can fail


def test_design_reproduces_its_file_and_the_texts_gamma(wb, tmp_path):
    """`amb-cosim design` rebuilds design.toml from machine.toml (mixsyn on Design B's inner loop
    with Sec 3.5.2's weights); gamma 0.97 where the text reports gamma = 1 for rho = 28."""
    import tomllib

    r = cli("design", "--machine", str(WB), "-o", str(tmp_path / "d.toml"))
    assert r.returncode == 0, r.stderr
    new, shipped = (tomllib.loads(p.read_text()) for p in (tmp_path / "d.toml", WB / "design.toml"))
    assert new["gamma"] == pytest.approx(shipped["gamma"], rel=1e-6)
    assert 0.9 < new["gamma"] <= 1.0
    assert new["export"] == shipped["export"]


def test_a_bad_design_table_is_one_line(tmp_path):
    """A machine whose [design] names no known method fails with one line and exit 2."""
    import shutil

    d = tmp_path / "m"
    shutil.copytree(WB, d)
    text = (d / "machine.toml").read_text().replace('method = "two_loop_mixsyn"', 'method = "loop_shaping"')
    (d / "machine.toml").write_text(text)
    r = cli("design", "--machine", str(d))
    assert r.returncode == 2
    assert "two_loop_mixsyn, robust_pd or acker" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_benchmark_cosimulation_equals_the_linear_prediction(tmp_path, fmu_cache, controller):
    """`amb-cosim benchmark wie-bernstein`: for every k of the grid a co-simulation of the plant
    FMU and the exported controller FMU (tustin at 1 ms) is recorded to MCAP; z and u of each
    recording equal the continuous closed loop's response to the same 1 ms pulse (derived here
    from Sec 3.1 and Fig 3.3) within 1 % of their peak; the text's settling spec holds at every
    k; the picture and the JSON results are written."""
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    r = cli("benchmark", "wie-bernstein", "-o", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "stable for" in r.stdout
    res = json.loads((tmp_path / "wie_bernstein.json").read_text())
    assert (tmp_path / "wie_bernstein.png").stat().st_size > 20_000
    ks = [g["k"] for g in res["grid"]]
    assert min(ks) == 0.5 and max(ks) == 2.0 and len(ks) >= 5
    for g in res["grid"]:
        sig = read_signals(tmp_path / f"wie_bernstein_k{g['k']:g}.mcap")
        t, z, u = sig["/plant"]["t"], sig["/plant"]["z"], sig["/controller"]["u"]
        Acl, Bw, C = loop_matrices(g["k"], controller)
        h = 1e-3
        Ad, Bd, Cd, _, _ = cont2discrete((Acl, Bw, C, np.zeros((2, 1))), h, method="zoh")
        x, pred = np.zeros(Acl.shape[0]), []
        for n in range(t.size):
            pred.append(Cd @ x)
            x = Ad @ x + Bd[:, 0] * (1000.0 if n == 0 else 0.0)
        pred = np.array(pred).T
        np.testing.assert_allclose(t, np.arange(t.size) * h, atol=1e-9)
        for name, got, want in (("z", z, pred[0]), ("u", u, pred[1])):
            assert np.max(np.abs(got - want)) < 0.01 * np.max(np.abs(want)), (g["k"], name)
        assert np.max(np.abs(z[t >= 15.0])) < 0.1
