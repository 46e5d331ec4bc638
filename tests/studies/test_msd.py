"""Resnik (1991) Ch 4: the MIMO mass-spring-dashpot plant against Table 4.1 and the legible rows
of its A matrix, our robust multivariable PD over 0.5 <= k <= 2, and design -> controller FMU ->
co-simulation -> MCAP against the linear prediction derived here."""

import json
import tomllib

import numpy as np
import pytest
from scipy.signal import cont2discrete

from amb_cosim import models

from conftest import cli

MSD = models.DATA / "msd"


def text_plant(k, b=0.002):
    """Sec 4.2 with m = 1: rows of masses 1 and 3 as printed, mass 2's by the same springs and
    dashpots (k5, b3 to mass 1, k3 to mass 3, k4, b2 to the ground); inputs u1, u2, w."""
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3] = [-3 * k, k, k, -2 * b, b, 0]  # -(k1+k2+k5), k5, k2, -(b1+b3), b3, 0
    A[4] = [k, -3 * k, k, b, -2 * b, 0]  # k5, -(k3+k4+k5), k3, b3, -(b2+b3), 0
    A[5] = [k, k, -3 * k, 0, 0, -b]  # k2, k3, -(k2+k3+k6), 0, 0, -b4
    B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    C = np.array([[1.0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]])
    return A, B, C


def controller():
    d = tomllib.loads((MSD / "design.toml").read_text())["ss"]
    return [np.atleast_2d(np.array(d[k], float)) for k in "ABCD"]


def loop(k):
    """u = K y (K carries its sign): (A_cl, B_w, C [y1, y2, u1, u2])."""
    A, B, C = text_plant(k)
    Ak, Bk, Ck, Dk = controller()
    Bu = B[:, :2]
    Acl = np.block([[A + Bu @ Dk @ C, Bu @ Ck], [Bk @ C, Ak]])
    Bw = np.vstack([B[:, 2:], np.zeros((Ak.shape[0], 1))])
    Cy = np.hstack([C, np.zeros((2, Ak.shape[0]))])
    Cu = np.hstack([Dk @ C, Ck])
    return Acl, Bw, np.vstack([Cy, Cu])


def test_plant_is_table_4_1_and_the_printed_rows():
    from amb_cosim.components.plants.definitions import definition

    model = definition("mass_spring_dashpot").model({"m1": 1.0, "m2": 1.0, "m3": 1.0, "k": 1.0, "b": 0.002})
    A, _, _ = text_plant(1.0)
    np.testing.assert_allclose(model.A[[3, 5]], A[[3, 5]], atol=1e-15)
    ev = np.linalg.eigvals(model.A)
    for p in (-0.001 + 1j, -0.001 + 2j, -0.003 + 2j):
        assert np.min(np.abs(ev - p)) < 5e-4 and np.min(np.abs(ev - p.conjugate())) < 5e-4, p
    assert model.B[3:, :].tolist() == np.eye(3).tolist() and [p.name for p in model.inputs] == ["u1", "u2", "w"]


def test_robust_pd_over_the_uncertainty():
    """The design file's controller stabilizes the plant at 61 values of k over [0.5, 2] with every
    closed-loop pole left of -0.3 1/s, and a unit impulse on mass 3 leaves |z1|, |z2| < 0.1 from
    15 s on at k = 0.5, 1, 2."""
    for k in np.linspace(0.5, 2.0, 61):
        assert np.max(np.linalg.eigvals(loop(k)[0]).real) < -0.3, k
    for k in (0.5, 1.0, 2.0):
        Acl, Bw, C = loop(k)
        Ad, _, Cd, _, _ = cont2discrete((Acl, Bw, C, np.zeros((4, 1))), 1e-2, method="zoh")
        x, z = Bw[:, 0].copy(), []
        for _ in range(3000):
            z.append(Cd[:2] @ x)
            x = Ad @ x
        z = np.abs(np.array(z))
        assert np.max(z[1500:]) < 0.1 and np.max(z) > 0.1, k


@pytest.mark.slow
def test_design_reproduces_its_file(tmp_path):
    r = cli("design", "--machine", str(MSD), "-o", str(tmp_path / "d.toml"))
    assert r.returncode == 0, r.stderr
    new, shipped = (tomllib.loads(p.read_text()) for p in (tmp_path / "d.toml", MSD / "design.toml"))
    np.testing.assert_allclose(np.array(new["ss"]["D"]), np.array(shipped["ss"]["D"]), rtol=1e-9)
    assert new["abscissa"] == pytest.approx(shipped["abscissa"], rel=1e-9) and new["export"] == shipped["export"]


@pytest.mark.slow
def test_benchmark_cosimulation_equals_the_linear_prediction(tmp_path, fmu_cache):
    """`amb-cosim benchmark msd`: every k of the grid co-simulated (plant FMU, controller FMU at
    1 ms, tustin) and recorded; y1, y2, u1, u2 equal the continuous loop's response to the same
    1 ms pulse within 1 % of their peaks; z settled within 15 s."""
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    r = cli("benchmark", "msd", "-o", str(tmp_path))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "msd.json").read_text())
    assert (tmp_path / "msd.png").stat().st_size > 20_000
    assert len(res["grid"]) >= 5
    for g in res["grid"]:
        sig = read_signals(tmp_path / f"msd_k{g['k']:g}.mcap")
        t = sig["/plant"]["t"]
        got = np.array([sig["/plant"]["y1"], sig["/plant"]["y2"], sig["/controller"]["u1"], sig["/controller"]["u2"]])
        Acl, Bw, C = loop(g["k"])
        Ad, Bd, Cd, _, _ = cont2discrete((Acl, Bw, C, np.zeros((4, 1))), 1e-3, method="zoh")
        x, want = np.zeros(Acl.shape[0]), []
        for n in range(t.size):
            want.append(Cd @ x)
            x = Ad @ x + Bd[:, 0] * (1000.0 if n == 0 else 0.0)
        want = np.array(want).T
        for i in range(4):
            assert np.max(np.abs(got[i] - want[i])) < 0.01 * np.max(np.abs(want[i])), (g["k"], i)
        assert np.max(np.abs(got[:2, t >= 15.0])) < 0.1
