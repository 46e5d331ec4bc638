"""Ackermann (1979): pole placement in the gain space and its three examples (Sec 4).

References are the text's numbers (Eq 37, 38, 41, the crane's k' and residuals) or derived here
from its equations (Eq 11, Eq 36, 39, 42) with numpy/scipy/python-control.
"""

import json

import numpy as np
import pytest
from scipy.linalg import expm

from amb_cosim import models
from amb_cosim.components.controllers.pole_placement import (
    circle_region_vertices,
    e_matrix,
    gains,
    largest_cube,
)

from conftest import cli

ACK = models.DATA / "ackermann"
A2 = np.array([[0.0, -4.0], [1.0, 4.0]])  # Eq 36
B2 = np.array([6 / 16, -5 / 16])
T = np.pi / 8


def crane(m_L, m_c=1000.0, l=10.0, g=10.0):
    """Eq 42 (x = crab position, crab velocity, rope angle, its rate), u the force on the crab."""
    w2 = (m_c + m_L) * g / (m_c * l)
    A = np.array([[0, 1, 0, 0], [0, 0, m_L * g / m_c, 0], [0, 0, 0, 1], [0, 0, -w2, 0]])
    B = np.array([[0], [1 / m_c], [0], [-1 / (m_c * l)]])
    return A, B


def zoh(A, B, h):
    n, m = B.shape
    M = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * h)
    return M[:n, :n], M[:n, n:]


def test_e_matrix_of_the_second_order_example_and_ackermanns_formula():
    """Eq 37: E = [[5, 6], [6, 4], [4, -8]]; k' = p' E equals python-control's acker (Eq 11) for
    any eigenvalues, here a few random sets, also for the crane at T = pi/8 (4th order)."""
    import control

    E = e_matrix(A2, B2)
    np.testing.assert_allclose(E, [[5, 6], [6, 4], [4, -8]], atol=1e-12)
    rng = np.random.default_rng(1)
    Ad, Bd = zoh(*crane(3000.0), T)
    for A, b in ((A2, B2.reshape(-1, 1)), (Ad, Bd)):
        E = e_matrix(A, b)
        n = A.shape[0]
        for _ in range(5):
            z = rng.uniform(-0.9, 0.9, n // 2) + 1j * rng.uniform(0, 0.5, n // 2)
            poles = np.concatenate([z, z.conj()]) if n % 2 == 0 else rng.uniform(-0.9, 0.9, n)
            k = gains(E, np.real(np.poly(poles)))
            np.testing.assert_allclose(k, np.ravel(control.acker(A, b, poles)), rtol=1e-8, atol=1e-9)
            np.testing.assert_allclose(
                np.sort_complex(np.linalg.eigvals(A - b @ k[None, :])), np.sort_complex(poles), atol=1e-7
            )


def test_the_unit_circle_maps_to_the_stability_triangle_and_its_largest_square():
    """Eq 38: vertices [21 6], [-1 -14], [-3 -10]; the largest axis-parallel square inside has its
    centre at [-0.454545, -10.727272] and half side 1.454545 = 16/11, eigenvalues 0.132, 0.686.
    Every gain inside the triangle is stable, every one outside is not (a grid over the plane)."""
    V = circle_region_vertices(e_matrix(A2, B2), -1.0, 1.0)
    np.testing.assert_allclose(V, [[21, 6], [-1, -14], [-3, -10]], atol=1e-9)
    c, h = largest_cube(V)
    np.testing.assert_allclose(c, [-5 / 11, -118 / 11], atol=1e-9)
    assert h == pytest.approx(16 / 11, rel=1e-9)
    ev = np.sort(np.linalg.eigvals(A2 - np.outer(B2, c)).real)
    np.testing.assert_allclose(ev, [0.132, 0.686], atol=1.5e-3)
    M = np.vstack([V.T, np.ones(3)])  # barycentric coordinates of a gain in the triangle
    for k1 in np.linspace(-6, 24, 31):
        for k2 in np.linspace(-16, 8, 25):
            radius = np.max(np.abs(np.linalg.eigvals(A2 - np.outer(B2, [k1, k2]))))
            if abs(radius - 1) < 1e-9:
                continue  # on the boundary
            lam = np.linalg.solve(M, [k1, k2, 1.0])
            assert (radius < 1) == bool(np.all(lam > 0)), (k1, k2)


@pytest.mark.parametrize("c", [0.5, 1.0, 2.0])
def test_dc_servo_e_matrix_is_eq_41(c):
    """Eq 41: E = [[1, 0, 0], [0, 1, 0], [0, -c, 1], [0, -1 + c^2, -1 - c]] for the DC servo of Eq 39."""
    A = np.array([[0, 1, 0], [0, -c, 1], [0, -1, -1.0]])
    np.testing.assert_allclose(
        e_matrix(A, [0, 0, 1.0]), [[1, 0, 0], [0, 1, 0], [0, -c, 1], [0, -1 + c * c, -1 - c]], atol=1e-12
    )


def test_dc_servo_design_point_under_sensor_failures():
    """c = 2, k = [1, 0.3, -0.3] (the text's "good first choice"): damping 0.85 with every sensor,
    at least 0.70 with the rate, the current or both sensors failed (their gains 0; the text's
    point lies, within its figure's precision, on the 1/sqrt(2) boundary for the rate sensor);
    with both failed the triple pole at s = -1 the text names."""
    from amb_cosim.orchestrator.studies.ackermann import dc_servo

    d = dc_servo(models.machine(ACK))
    f = d["sensor_failures"]
    assert f["none"]["damping"] == pytest.approx(0.85, abs=1e-3)
    assert min(x["damping"] for x in f.values()) > 0.70
    np.testing.assert_allclose(np.array(f["x2+x3"]["eigenvalues"]).real, -1.0, atol=1e-4)


def test_crane_first_design_eigenvalues():
    """The printed k' = [500 1927 7867 -788] at 3000 kg and T = pi/8 places the z-plane
    eigenvalues at 0.4876 +/- 0.3026j (pendulum, damping 1/sqrt(2)) and 0.8657 +/- 0.1177j (the
    text's 0.3657 is a slip); Eq 11 for those eigenvalues (our design file) gives k' within 0.5 %."""
    import tomllib

    Ad, Bd = zoh(*crane(3000.0), T)
    ev = np.linalg.eigvals(Ad - Bd @ np.array([[500, 1927, 7867, -788.0]]))
    for z in (0.4876 + 0.3026j, 0.8657 + 0.1177j):
        assert np.min(np.abs(ev - z)) < 1e-3 and np.min(np.abs(ev - z.conjugate())) < 1e-3
    k = np.array(tomllib.loads((ACK / "design.toml").read_text())["state_feedback"]["K"][0])
    np.testing.assert_allclose(k, [500, 1927, 7867, -788], rtol=5e-3)


@pytest.mark.slow
def test_crane_benchmark_cosimulation(tmp_path, fmu_cache):
    """`amb-cosim benchmark ackermann`: the sampled-data loop co-simulated (crane FMU at T/16,
    state-feedback FMU at T) for both printed designs and both loads equals the exact sampled-data
    prediction of Eq 42-43 derived here within 1 % of the peak (in fact to rounding); |u| <= 5000 N
    (specification i); the residual load oscillation after 10 s is the text's 4.3 % / 12.3 % for
    the first design and 6.4 % for the second at 3000 kg (within 0.2 % of the initial 10 m; the
    first design at 1000 kg within 1 %), and 3.9 % where the text reports 3 % for the second at
    1000 kg (within 1 %)."""
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    r = cli("benchmark", "ackermann", "-o", str(tmp_path))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "ackermann.json").read_text())
    assert (tmp_path / "ackermann.png").stat().st_size > 20_000
    text = {
        ("first", 3000.0): (4.3, 0.2),
        ("first", 1000.0): (12.3, 1.0),
        ("second", 3000.0): (6.4, 0.2),
        ("second", 1000.0): (3.0, 1.0),
    }
    k_text = {"first": [500.0, 1927.0, 7867.0, -788.0], "second": [500.0, 1927.0, 4000.0, 0.0]}
    seen = set()
    for run in res["crane"]["runs"]:
        name = run["design"].split()[-1]
        if name not in k_text:
            continue
        seen.add((name, run["load"]))
        sig = read_signals(run["mcap"])
        t, xl, u = sig["/plant"]["t"], sig["/plant"]["x_load"], sig["/controller"]["u"]
        h = T / 16
        np.testing.assert_allclose(t, np.arange(t.size) * h, atol=1e-9)
        A, B = crane(run["load"])
        Ah, Bh = zoh(A, B, h)
        x, pred, upred = np.array([10.0, 0, 0, 0]), [], []
        for n in range(t.size):
            if n % 16 == 0:
                uk = -np.array(k_text[name]) @ x
            pred.append(x[0] + 10.0 * x[2])
            upred.append(uk)
            x = Ah @ x + Bh[:, 0] * uk
        pred, upred = np.array(pred), np.array(upred)
        assert np.max(np.abs(xl - pred)) < 0.01 * np.max(np.abs(pred))
        assert np.max(np.abs(u - upred)) < 0.01 * np.max(np.abs(upred))
        assert np.max(np.abs(u)) <= 5000.0 + 1e-6
        want, tol = text[(name, run["load"])]
        got = np.max(np.abs(xl[t >= 10.0 - 1e-9])) / 10.0 * 100
        assert got == pytest.approx(run["residual_percent"], rel=1e-9)
        assert abs(got - want) <= tol, (name, run["load"], got, want)
    assert seen == set(text)
    # `plot` draws a recording without rotor signals as one time-series panel per instance
    png = tmp_path / "crane.png"
    r = cli("plot", res["crane"]["runs"][0]["mcap"], "-o", str(png))
    assert r.returncode == 0, r.stderr
    import matplotlib.image

    height, width = matplotlib.image.imread(png).shape[:2]
    assert (width, height) == (12 * 110, round(2.8 * 2 * 110))  # /plant and /controller
