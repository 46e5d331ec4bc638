"""The robust-stability margin of the unbalance compensation (Lantto 1999 Eq 42-43) against the
decrement computed directly: the whole numerical range of L lies in the half-plane of Fig 40 exactly
when the largest singular value of I - k (I + L)^-1 is below 1."""

import numpy as np

from amb_cosim.components.analysis.compensation import compensation_margin, intervals
from amb_cosim.components.analysis.nyquist import densify, uncertainty_region

RNG = np.random.default_rng(7)


def decrement(L: np.ndarray, k: complex) -> np.ndarray:
    n = L.shape[-1]
    return np.linalg.svd(np.eye(n) - k * np.linalg.inv(np.eye(n) + L), compute_uv=False)[..., 0]


def test_the_margin_is_positive_exactly_where_the_decrement_is_below_one():
    R = 0.3 * (RNG.normal(size=(400, 4, 4)) + 1j * RNG.normal(size=(400, 4, 4)))  # non-normal
    for k in (0.2, 0.2 * np.exp(-1j * np.pi / 2), 0.5 * np.exp(1j * np.pi / 4)):
        # ranges about a point a little inside the half-plane's border, so that both cases occur
        L = R + (-1 + k / 2 + 0.6 * k / abs(k)) * np.eye(4)
        m = compensation_margin(L[None], k)
        d = decrement(L, k)
        clear = np.abs(d - 1.0) > 1e-6
        assert ((m > 0) == (d < 1))[clear].all()
        assert 0.05 < (m > 0).mean() < 0.95  # both cases occur


def test_a_scalar_loop_gives_the_half_plane_of_eq_43():
    lam = np.array([-0.5 + 0.3j, -1.5 - 0.2j, 2.0 + 1j])
    k = 0.2 * np.exp(-1j * np.pi / 3)
    m = compensation_margin(lam[None, :, None, None], k)
    assert np.allclose(m, np.real((lam + 1) * np.conj(k)) - abs(k) ** 2 / 2)


def test_the_uncertainty_region_is_the_worst_common_input_gain():
    """A region of one point 1/kappa (K_in = kappa I) is the nominal margin of kappa L; the Fig A4
    region is at most the worst of its real gains 0.5 .. 1.5."""
    L = 0.5 * (RNG.normal(size=(50, 4, 4)) + 1j * RNG.normal(size=(50, 4, 4)))
    k = 0.2 * np.exp(-1j * np.pi / 3)
    for kappa in (0.5, 1.5):
        assert np.allclose(
            compensation_margin(L[None], k, np.array([1 / kappa])), compensation_margin(kappa * L[None], k)
        )
    region = compensation_margin(L[None], k, densify(uncertainty_region()))
    worst_real = np.minimum(compensation_margin(0.5 * L[None], k), compensation_margin(1.5 * L[None], k))
    assert (region <= worst_real + 1e-12).all() and (region < worst_real - 1e-3).any()


def test_intervals():
    x = np.arange(10.0)
    ok = np.array([0, 1, 1, 0, 0, 1, 0, 1, 1, 1], bool)
    assert intervals(x, ok) == [(1.0, 2.0), (5.0, 5.0), (7.0, 9.0)]
    assert intervals(x, np.zeros(10, bool)) == []
