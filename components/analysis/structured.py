"""Structured numerical range of the radial AMB loop (Lantto 1999 Eq 26, A16-A22).

For L = K_in (C K_out R) with the symmetric structure of Eq A21, the open loop without K_in is
M = [[A, B], [-B, A]] in channel order (1x, 2x, 1y, 2y); the unitary U of Eq A22 turns it into
diag(A - jB, A + jB), and the scalings that commute with every allowed K_in are
D = diag(D1, D1), D1 = diag(1, sqrt(d)), d > 0. The structured numerical range is the
intersection over d of the convex hull of phi(D1 M_k D1^-1) over the 2x2 bounding matrices M_k
(both blocks, every K_out vertex).

Its lower bound in a direction alpha is found by bisection on a (Eq A19): a is feasible when
some d makes every Hermitian part of e^{-j alpha} D1 M_k D1^-1 minus a I positive semidefinite,
which for each k holds on an interval of d (the quadratic of Eq A20; here written for
D1 = diag(1, sqrt(d)) acting as D1 M D1^-1).
"""

from __future__ import annotations

import numpy as np

from .numerical_range import symmetric_blocks


def _feasible(l11, l12, l21, l22, a):
    """For arrays (..., N) of bounding-matrix entries and test values a (...): is some d > 0 good?"""
    p = l11.real - a[..., None]
    q = l22.real - a[..., None]
    ok = (p >= 0) & (q >= 0)
    b = 4 * p * q - 2 * (l12 * l21).real  # |l21|^2 d^2 - b d + |l12|^2 <= 0
    c2, c0 = np.abs(l21) ** 2, np.abs(l12) ** 2
    disc = b * b - 4 * c2 * c0
    ok &= (disc >= 0) & (b >= 0)
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(c2 > 0, (b - sq) / (2 * c2), np.where(b > 0, c0 / b, np.inf))
        hi = np.where(c2 > 0, (b + sq) / (2 * c2), np.inf)
    lo = np.where(c0 == 0, 0.0, lo)
    lo = np.where(ok, lo, np.inf)
    hi = np.where(ok, hi, -np.inf)
    return lo.max(axis=-1) <= hi.min(axis=-1)


def structured_lower_bound(M: np.ndarray, alpha: np.ndarray, iters: int = 40) -> np.ndarray:
    """a_opt(alpha): min Re(z e^{-j alpha}) over the structured range of 2x2 matrices M (N, F, 2, 2).

    Returns (F, len(alpha)).
    """
    rot = np.exp(-1j * np.asarray(alpha))  # (D,)
    L = M[:, :, None, :, :] * rot[None, None, :, None, None]  # (N, F, D, 2, 2)
    L = np.moveaxis(L, 0, -3)  # (F, D, N, 2, 2)
    l11, l12, l21, l22 = L[..., 0, 0], L[..., 0, 1], L[..., 1, 0], L[..., 1, 1]
    H = 0.5 * (L + np.conj(np.swapaxes(L, -1, -2)))
    a_lo = np.linalg.eigvalsh(H)[..., 0].min(axis=-1)  # D = I is always feasible
    ev = np.linalg.eigvals(L).real
    a_hi = np.minimum(np.minimum(ev.min(axis=-1), l11.real), l22.real).min(axis=-1)
    for _ in range(iters):
        mid = 0.5 * (a_lo + a_hi)
        good = _feasible(l11, l12, l21, l22, mid)
        a_lo = np.where(good, mid, a_lo)
        a_hi = np.where(good, a_hi, mid)
    return a_lo


def structured_support(M4: np.ndarray, directions: int = 72, iters: int = 40) -> np.ndarray:
    """Support function h(alpha) of the structured range of 4x4 loops M4 (V, F, 4, 4) -> (F, directions).

    ``M4`` are the bounding open loops without K_in (e.g. one per K_out vertex) in channel order
    1x, 2x, 1y, 2y; h(alpha) = -a_opt(alpha + pi).
    """
    blocks = symmetric_blocks(M4)  # (2, V, F, 2, 2)
    blocks = blocks.reshape(-1, *blocks.shape[2:])  # (2V, F, 2, 2)
    alpha = 2 * np.pi * np.arange(directions) / directions
    return -structured_lower_bound(blocks, alpha + np.pi, iters)
