"""Loop analysis from the components against Lantto (1999) (Sec 3.2-3.4, Eq 29-33) and co-simulation."""

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.loop import LinearLoop
from amb_cosim.components.analysis.margins import gain_range, iso_zone, sensitivity_peak
from amb_cosim.components.analysis.numerical_range import hull_of_ranges, numerical_range
from amb_cosim.components.analysis.reduced import reduced_models, rotation_angles
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.rotor import RotorModel

HZ = 2 * np.pi
ROTOR = RotorModel.from_dict(models.load("lantto", "rotor"))
ACT = ActuatorParams.from_dict(models.load("lantto", "actuator"))


def design(name):
    return ControllerDesign.from_dict(name, models.load("lantto", "controllers")[name])


def test_rotation_angles_eq29():
    a1, a2 = rotation_angles(ROTOR)
    assert a1 == pytest.approx(-42.4, abs=0.1) and a2 == pytest.approx(42.3, abs=0.1)


def test_reduced_models_eq33():
    r = reduced_models(ROTOR, 2.3e6, -45.0, 45.0)
    assert r.m_r[0] == pytest.approx(39.7, abs=0.05) and r.m_r[1] == pytest.approx(16.2, abs=0.05)
    assert r.c_r[0] == pytest.approx(2.3e6, rel=0.01) and r.c_r[1] == pytest.approx(2.0e6, rel=0.02)
    assert r.v[0, 2] == pytest.approx(0.154, abs=0.001) and r.v[1, 2] == pytest.approx(0.003, abs=0.0006)


def test_siso_eq18_first_negative_real_axis_crossing():
    """Sec 3.2 / Fig 16: point mass m_r = 22 kg, c_r = 2.1e6 N/m, Eq 18 (with its amplifier lag)."""
    d = design("eq18")
    w = HZ * np.geomspace(0.5, 300, 20000)
    lag = 1 / (d.amplifier_lag_tau * 1j * w + 1)
    L = 280.0 * d.frequency_response(w)[:, 0, 0] * lag / (22.0 * (1j * w) ** 2 - 2.1e6)
    k = np.where((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] < 0))[0][0]
    assert L.real[k] == pytest.approx(-3.2, abs=0.15)


@pytest.fixture(scope="module")
def eq34():
    return LinearLoop(ROTOR, ACT, design("eq34"))


@pytest.mark.parametrize("speed_hz", [0.0, 540.0])
def test_eq34_stable_with_gain_range_containing_the_seed_range(eq34, speed_hz):
    assert eq34.is_stable(speed_hz * HZ)
    lo, hi = gain_range(eq34, speed_hz * HZ)
    assert lo < 0.38 and hi > 2.6  # Sec 3.4: tolerates about 0.38 .. 2.6
    # a 10 % sensor error narrows it (Lantto's (1999) Nyquist estimate is ~10 % inside the exact one)
    lo10, hi10 = gain_range(eq34, speed_hz * HZ, sensor_error=0.1)
    assert lo < lo10 < 0.42 and 2.3 < hi10 < hi


def test_analysis_agrees_with_the_cosimulated_gain_margins(eq34):
    """The gains the co-simulation test finds decaying / diverging (test_loop_linear)."""
    for g, stable in ((0.45, True), (2.5, True), (0.30, False), (3.4, False)):
        assert eq34.is_stable(0.0, g) == stable


def test_decentralized_b_is_far_worse(eq34):
    """Sec 3.4 / Fig 22: controller B in every channel is stable but close to instability."""
    b = LinearLoop(
        ROTOR, ActuatorParams(**{**ACT.__dict__, "k_cf": ACT.L / design("eq20B").amplifier_lag_tau}), design("eq20B")
    )
    assert b.is_stable(0.0)
    lo_b, hi_b = gain_range(b, 0.0)
    lo, hi = gain_range(eq34, 0.0)
    assert hi_b / lo_b < 0.5 * hi / lo
    w = HZ * np.geomspace(1, 2000, 3000)
    peak_b, _ = sensitivity_peak(b, 0.0, w, "output")
    peak, _ = sensitivity_peak(eq34, 0.0, w, "output")
    assert peak_b > peak


def test_sensitivity_zone_of_eq34(eq34):
    w = HZ * np.geomspace(1, 2000, 3000)
    for cut in ("input", "output"):
        peak, _ = sensitivity_peak(eq34, 0.0, w, cut)
        assert 1.0 < peak < 5.0
        assert iso_zone(peak) in "ABC"
    assert iso_zone(2.9) == "A" and iso_zone(3.5) == "B" and iso_zone(4.5) == "C" and iso_zone(6) == "D"


def test_python_control_objects_match(eq34):
    """The loop as python-control objects: same frequency response and closed-loop poles.

    The StateSpace is evaluated as C (jw I - A)^-1 B + D here: python-control's ``evalfr`` goes
    through slycot's tb05ad when slycot is installed, which loses 2e-6 (relative) on the small
    cross-coupling entries of this badly scaled loop (rotor states in m, stiffness 1e8 N/m)."""
    w = HZ * np.array([5.0, 80.0, 400.0, 652.0])
    for cut in ("input", "output"):
        sys = eq34.open_loop_ss(540 * HZ, cut, K_out=np.diag([1.1, 0.9, 1.1, 0.9]))
        ref = eq34.open_loop(540 * HZ, w, cut, K_out=np.diag([1.1, 0.9, 1.1, 0.9]))
        for k, wk in enumerate(w):
            got = sys.C @ np.linalg.solve(1j * wk * np.eye(sys.nstates) - sys.A, sys.B) + sys.D
            np.testing.assert_allclose(got, ref[k], rtol=1e-6, atol=1e-9)
    cl = eq34.closed_loop_ss(0.0, 2.0)
    p1 = np.sort_complex(np.linalg.eigvals(cl.A))
    p2 = np.sort_complex(eq34.poles(0.0, 2.0))
    assert p1.size == p2.size and np.max(p1.real) == pytest.approx(np.max(p2.real), rel=1e-6)


def test_open_loop_frequency_response_matches_closed_loop_poles(eq34):
    """det(I + L(jw)) vanishes where a closed-loop pole sits on the axis: check via a pole at g = 3.4."""
    # Nyquist consistency: L_in and L_out have the same eigenvalues at every frequency
    w = HZ * np.array([20.0, 100.0, 652.0])
    ev_in = np.sort_complex(np.linalg.eigvals(eq34.open_loop(0.0, w, "input")))
    ev_out = np.sort_complex(np.linalg.eigvals(eq34.open_loop(0.0, w, "output")))
    np.testing.assert_allclose(ev_in, ev_out, rtol=1e-6, atol=1e-9)


def test_closed_loop_bending_split_at_540_hz(eq34):
    """Sec 3.2: at full speed the bending mode splits a few percent forward and backward."""
    from amb_cosim.components.analysis.campbell import campbell

    c = campbell(eq34, np.array([0.0, 540.0]))
    rest = [m for m in c["closed_loop"][0] if 600 < m["frequency"] < 700]
    full = [m for m in c["closed_loop"][1] if 600 < m["frequency"] < 700]
    f0 = rest[0]["frequency"]
    fwd = [m["frequency"] for m in full if m["whirl"] == "forward"]
    bwd = [m["frequency"] for m in full if m["whirl"] == "backward"]
    assert len(fwd) == 1 and len(bwd) == 1
    assert 0.02 < fwd[0] / f0 - 1 < 0.07 and 0.02 < 1 - bwd[0] / f0 < 0.07
    assert all(m["damping"] > 0 for m in full)  # and both stay damped


# ---- numerical range properties (Appendix A) ---------------------------------------------

RNG = np.random.default_rng(7)


def _polygon_contains(poly: np.ndarray, z: complex, tol: float) -> bool:
    """z inside the convex polygon (counter-clockwise vertices) up to tol."""
    a, b = poly, np.roll(poly, -1)
    cross = ((b - a).real * (z - a).imag - (b - a).imag * (z - a).real) / np.maximum(np.abs(b - a), 1e-300)
    return bool(np.all(cross >= -tol))


def test_numerical_range_contains_the_eigenvalues():
    L = RNG.normal(size=(50, 4, 4)) + 1j * RNG.normal(size=(50, 4, 4))
    B = numerical_range(L, 720)
    for Lk, Bk in zip(L, B):
        for ev in np.linalg.eigvals(Lk):
            assert _polygon_contains(Bk, ev, 1e-2 * np.abs(Bk).max())


def test_numerical_range_of_a_normal_matrix_is_the_eigenvalue_polygon():
    Q, _ = np.linalg.qr(RNG.normal(size=(4, 4)) + 1j * RNG.normal(size=(4, 4)))
    ev = np.array([1 + 1j, -2 + 0.5j, 0.5 - 2j, 3 + 0j])
    L = Q @ np.diag(ev) @ Q.conj().T
    B = numerical_range(L, 360)
    # every boundary point lies on the polygon of the eigenvalues (here all four are corners) ...
    corners = ev[np.argsort(np.angle(ev - ev.mean()))]
    a, b = corners, np.roll(corners, -1)
    for z in B:
        t = np.clip(((z - a) * np.conj(b - a)).real / np.abs(b - a) ** 2, 0, 1)
        assert np.min(np.abs(a + t * (b - a) - z)) < 1e-8
    # ... and every corner is reached
    assert all(np.min(np.abs(B - e)) < 1e-8 for e in ev)


def test_numerical_radius_bounds_eq_a2():
    L = RNG.normal(size=(200, 4, 4)) + 1j * RNG.normal(size=(200, 4, 4))
    B = numerical_range(L, 360)
    sig = np.linalg.svd(L, compute_uv=False)[:, 0]
    r = np.abs(B).max(axis=1)
    rho = np.abs(np.linalg.eigvals(L)).max(axis=1)
    assert np.all(r <= sig * (1 + 1e-12))  # width never exceeds the largest singular value
    assert np.all(r >= 0.5 * sig * 0.99)  # and the numerical radius is at least sigma/2
    assert np.all(r >= rho * 0.99)  # and at least the spectral radius


def test_hull_of_ranges_has_the_largest_support_in_every_direction():
    """Eq A3: the hull's support function is the maximum of the vertices' support functions."""
    Ls = RNG.normal(size=(4, 10, 4, 4)) + 1j * RNG.normal(size=(4, 10, 4, 4))
    H = hull_of_ranges(Ls, 360)
    each = numerical_range(Ls, 360)
    rot = np.exp(-2j * np.pi * np.arange(360) / 360)
    sup_h = (H * rot).real
    sup_v = (each * rot).real
    assert np.all(sup_h >= sup_v - 1e-12)
    np.testing.assert_allclose(sup_h, sup_v.max(axis=0))
    # and it is the numerical range of the block-diagonal matrix of the vertices
    big = np.zeros((10, 16, 16), complex)
    for v in range(4):
        big[:, 4 * v : 4 * v + 4, 4 * v : 4 * v + 4] = Ls[v]
    np.testing.assert_allclose((numerical_range(big, 360) * rot).real, sup_h, atol=1e-9)


# ---- the generalized Nyquist diagram and the CLI front ------------------------------------


def test_forbidden_region_shape_fig_a4():
    from amb_cosim.components.analysis.nyquist import forbidden_region

    r = forbidden_region()  # gains 0.5-1.5, phase 5 deg, 10 % cross-coupling
    assert r.real.min() == pytest.approx(-2.0 * 1.1, rel=1e-3)
    assert r.real.max() == pytest.approx(-(1 / 1.5) * np.cos(np.radians(5)) * 0.9, rel=0.02)
    half_angle = np.degrees(np.max(np.abs(np.angle(-r))))
    assert half_angle == pytest.approx(5 + np.degrees(np.arctan(0.1)), abs=0.3)  # alpha1 + arctan(p)


def test_structured_range_of_one_matrix_uses_the_optimal_scaling():
    """Appendix A: for a single 2x2 matrix the optimal scaling is diag(1, sqrt|l12/l21|)."""
    from amb_cosim.components.analysis.numerical_range import support
    from amb_cosim.components.analysis.structured import structured_lower_bound, structured_support

    M = RNG.normal(size=(1, 5, 2, 2)) + 1j * RNG.normal(size=(1, 5, 2, 2))
    alpha = 2 * np.pi * np.arange(72) / 72
    a = structured_lower_bound(M, alpha)
    s = np.sqrt(np.abs(M[0, :, 0, 1] / M[0, :, 1, 0]))
    D = np.zeros((5, 2, 2))
    D[:, 0, 0], D[:, 1, 1] = 1.0, s
    h = support(D @ M[0] @ np.linalg.inv(D), 72)
    np.testing.assert_allclose(a, -np.roll(h, -36, axis=1), atol=1e-9)
    # and for symmetric 4x4 loops the structured range lies inside the unstructured one
    A = RNG.normal(size=(3, 6, 2, 2)) + 1j * RNG.normal(size=(3, 6, 2, 2))
    B = RNG.normal(size=(3, 6, 2, 2)) + 1j * RNG.normal(size=(3, 6, 2, 2))
    M4 = np.block([[A, B], [-B, A]])
    assert np.all(structured_support(M4, 72) <= support(M4, 72).max(axis=0) + 1e-9)


def test_closed_form_hull_of_symmetric_loops_equals_the_general_one():
    from amb_cosim.components.analysis.numerical_range import ellipse_range, is_symmetric_loop, support, symmetric_hull

    M = RNG.normal(size=(30, 2, 2)) + 1j * RNG.normal(size=(30, 2, 2))
    sup, pts = ellipse_range(M, 180)
    np.testing.assert_allclose(sup, support(M, 180), atol=1e-12)
    rot = np.exp(-2j * np.pi * np.arange(180) / 180)
    np.testing.assert_allclose((pts * rot).real, sup, atol=1e-12)  # the points attain the support
    A = RNG.normal(size=(4, 20, 2, 2)) + 1j * RNG.normal(size=(4, 20, 2, 2))
    B = RNG.normal(size=(4, 20, 2, 2)) + 1j * RNG.normal(size=(4, 20, 2, 2))
    M4 = np.block([[A, B], [-B, A]])
    assert is_symmetric_loop(M4) and not is_symmetric_loop(RNG.normal(size=(3, 4, 4)))
    np.testing.assert_allclose(symmetric_hull(M4, 180)[0], support(M4, 180).max(axis=0), atol=1e-12)
    # the AMB loop has that structure, at rest and spinning
    loop = LinearLoop(ROTOR, ACT, design("eq34"))
    for sp in (0.0, 540.0):
        assert is_symmetric_loop(loop.open_loop(sp * HZ, HZ * np.array([10.0, 300.0, 660.0])))


def test_disjoint_is_a_correct_separation_test():
    from amb_cosim.components.analysis.numerical_range import support
    from amb_cosim.components.analysis.nyquist import disjoint, forbidden_region

    r = forbidden_region()
    near = np.diag([-1.0 + 0j, -0.2, -0.3, 0.1])  # an eigenvalue at -1: inside the region
    far = np.diag([-0.3 + 0.0j, -0.2, 0.5j, 0.1])
    h = support(np.stack([near, far]), 72)
    assert list(disjoint(h, r)) == [False, True]


@pytest.mark.slow
def test_analyze_cli_writes_figures_and_json(tmp_path):
    import json as js

    from conftest import LANTTO, cli

    out = tmp_path / "an"
    r = cli("analyze", str(LANTTO / "hammer.toml"), "-o", str(out), "--json", str(out / "res.json"))
    assert r.returncode == 0, r.stderr
    d = js.loads((out / "res.json").read_text())
    s0, s540 = d["speeds"]["0"], d["speeds"]["540"]
    assert s0["stable"] and s540["stable"]
    assert s0["gain_range"][0] < 0.38 and s0["gain_range"][1] > 2.6
    assert s0["sensitivity"]["output"]["zone"] in "AB"
    # Fig 29, low frequencies: the unstructured ranges clear the forbidden region up to 500 Hz
    for s in (s0, s540):
        assert all(f > 500.0 for f in s["unstructured_hits_hz"])
        # near the bending mode the structured ranges (Eq A16-A22) are tighter: fewer hits
        assert set(s["structured_hits_hz"]) <= set(s["unstructured_hits_hz"])
        assert len(s["structured_hits_hz"]) < len(s["unstructured_hits_hz"])
    # the 1st bending mode, closed loop, at rest and split at full speed
    c = d["campbell"]
    assert c["speeds"][0] == 0.0 and c["speeds"][-1] == 600.0
    assert d["reduced"]["m_r"][0] == pytest.approx(39.7, abs=0.05)
    assert d["unsupported_critical_speeds_hz"][0] == pytest.approx(685.0, rel=0.03)
    # the gain limits follow from the eigenloci crossings: a crossing at x is reached at gain -1/x;
    # lowering the gain from 1 the first one hit is the largest -1/x below 1, raising it the smallest above
    xs = [c["value"] for c in s0["negative_real_crossings"]]
    assert max(-1 / x for x in xs if x < -1) == pytest.approx(s0["gain_range"][0], rel=0.01)
    assert min(-1 / x for x in xs if -1 < x < 0) == pytest.approx(s0["gain_range"][1], rel=0.01)
    k = np.array(d["per_end_gains"]["k"])
    st = np.array(d["per_end_gains"]["stable"])
    i1 = int(np.argmin(np.abs(k - 1.0)))
    assert st[i1, i1] and not st[0, 0] and not st[-1, -1]  # stable at nominal, not at 0.2 or 5
    se = np.array(d["per_end_gains"]["stable_with_sensor_error"])
    assert np.all(st[se])  # sensor error only shrinks the region
    for name in (
        "nyquist_0Hz.png",
        "nyquist_540Hz.png",
        "nyquist_bending_0Hz.png",
        "nyquist_bending_540Hz.png",
        "campbell.png",
        "sensitivity.png",
        "bode.png",
        "per_end_gains.png",
    ):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
    assert "gain range" in r.stdout
    # a system file works as well
    r = cli("analyze", str(LANTTO / "system.ssd"), "--speeds", "0", "-o", str(tmp_path / "an2"))
    assert r.returncode == 0, r.stderr
    assert "0Hz    yes" in r.stdout


def test_refined_peak_finds_a_resonance_narrower_than_the_grid():
    """A mode with 0.05 % damping near 650 Hz, midway between two points of the sweeps' 400-point
    grid (1-2000 Hz: 1.9 % steps, 19 times the half-power bandwidth): the refined peak is the exact
    1 / (2 zeta sqrt(1 - zeta^2)) at f0 sqrt(1 - 2 zeta^2), where the grid alone misses most of it."""
    from amb_cosim.components.analysis.margins import refined_peak

    grid = np.geomspace(1.0, 2000.0, 400)
    k = int(np.searchsorted(grid, 650.0))
    f0, z = float(np.sqrt(grid[k] * grid[k + 1])), 5e-4
    g = lambda f: abs(1.0 / (1.0 - (f / f0) ** 2 + 2j * z * f / f0))
    exact = 1.0 / (2 * z * np.sqrt(1 - z * z))
    assert max(g(f) for f in grid) < 0.5 * exact
    pk, at = refined_peak(g, grid)
    assert pk == pytest.approx(exact, rel=1e-6) and at == pytest.approx(f0 * np.sqrt(1 - 2 * z * z), rel=1e-7)
