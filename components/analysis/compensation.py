"""Robust stability of the adaptive unbalance compensation (Lantto 1999 Sec 4.3, Eq 42-43, Fig 40-41).

With the compensation running, the synchronous controlled force follows
F(n+1) = [I - k_unb (I + L)^-1] F(n) (Eq 42), L = K_in L_F0 the open loop at the plant input at the
rotation frequency. An eigenvalue l of L gives the eigenvalue (l - (-1 + k_unb)) / (l + 1) (Eq 43):
convergence needs every l closer to -1 + k_unb than to -1, the half-plane
Re((l + 1) conj(k_unb)) > |k_unb|^2 / 2 (Fig 40). Lantto asks it of the whole numerical range
(then the largest singular value, the decrement, is below 1 too), and for robust stability of
the ranges divided by every member b of the uncertainty region phi(K_in) (Sec 4.3; Eq 24: the
eigenvalues of K_in L0 lie in phi(L0) / phi(K_in)).

For a fixed point a of the range, Re((a / b + 1) conj(k)) is harmonic in b, so its least value over
the convex region phi(K_in) is on the region's boundary; over the convex numerical range it is the
support function in the opposite direction. The margin below is therefore exact up to the
sampling of the region's boundary. For loops with the radial AMB's rotational symmetry the
support comes in closed form from the two 2x2 blocks' elliptical ranges (Eq A22,
:mod:`.numerical_range`), else from the largest eigenvalue of the Hermitian part.
"""

from __future__ import annotations

import numpy as np

from .numerical_range import ellipse_support, is_symmetric_loop, symmetric_blocks


def compensation_margin(L: np.ndarray, k_unb: complex, region: np.ndarray | None = None) -> np.ndarray:
    """min over a in the ranges and b in ``region`` of Re((a / b + 1) conj(k)) - |k|^2 / 2, per frequency.

    ``L``: open loops (V, F, N, N) -- V vertex matrices whose ranges' hull is taken (the sensor-error
    vertices), F frequencies (speeds). ``region``: boundary points of phi(K_in)
    (:func:`nyquist.uncertainty_region`, densified along its edges: :func:`nyquist.densify`); ``None`` is the nominal
    K_in = I. Positive: the compensation with gain ``k_unb`` converges robustly at that speed.
    """
    L = np.asarray(L, complex)
    b = np.ones(1, complex) if region is None else np.asarray(region, complex).ravel()
    c = np.conj(k_unb) / b  # Re(a conj(k) / b) = Re(a c)
    # min over the hull of Re(a c) = -|c| h(theta), theta the direction of -conj(c)
    theta = -(np.angle(c) + np.pi)
    if L.shape[-2:] == (4, 4) and is_symmetric_loop(L):
        blocks = symmetric_blocks(L)  # (2, V, F, 2, 2)
        h = ellipse_support(blocks, theta).max(axis=(0, 1))  # (F, B): the hull's support
    else:
        M = np.exp(-1j * theta)[None, None, :, None, None] * L[:, :, None]
        H = 0.5 * (M + np.conj(np.swapaxes(M, -1, -2)))
        h = np.linalg.eigvalsh(H)[..., -1].max(axis=0)  # (F, B): the hull's support
    return (-np.abs(c)[None, :] * h + np.real(np.conj(k_unb)) - abs(k_unb) ** 2 / 2).min(axis=1)


def intervals(x: np.ndarray, ok: np.ndarray) -> list[tuple[float, float]]:
    """The runs of consecutive True in ``ok`` as (first x, last x) pairs, in order."""
    out, start = [], None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = i
        if start is not None and (not flag or i == len(ok) - 1):
            end = i if flag else i - 1
            out.append((float(x[start]), float(x[end])))
            start = None
    return out
