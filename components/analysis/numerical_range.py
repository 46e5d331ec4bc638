"""Numerical range (field of values) of square complex matrices, vectorized (Appendix A).

phi(L) = {x^H L x : x^H x = 1} is convex and contains the eigenvalues. Its support in the
direction alpha is the largest eigenvalue of the Hermitian part of e^{-j alpha} L
(Eq A1-A2, Fig A2); the eigenvector x gives the boundary point x^H L x.

Fast path for the radial AMB loop: a 4x4 open loop with the rotational symmetry
[[A, B], [-B, A]] is unitarily similar to diag(A - jB, A + jB) (Eq A22), so its numerical range
is the convex hull of the ranges of two 2x2 matrices, and the range of a 2x2 matrix is an
elliptical disk with the eigenvalues as foci and minor axis sqrt(tr(M^H M) - |l1|^2 - |l2|^2)
(the elliptical range theorem): closed form, no eigen-solver per direction.
"""

from __future__ import annotations

import numpy as np


def numerical_range(L: np.ndarray, directions: int = 180) -> np.ndarray:
    """Boundary points of phi(L): complex array (..., directions) for L of shape (..., N, N).

    Points are ordered by direction alpha = 2 pi k / directions (counter-clockwise); their
    polygon is an inner approximation of the convex boundary that tightens as directions grow.
    """
    L = np.asarray(L, complex)
    alpha = 2 * np.pi * np.arange(directions) / directions
    rot = np.exp(-1j * alpha)[:, None, None]  # (d, 1, 1)
    La = rot * L[..., None, :, :]  # (..., d, N, N)
    H = 0.5 * (La + np.conj(np.swapaxes(La, -1, -2)))
    _, vecs = np.linalg.eigh(H)
    x = vecs[..., :, -1]  # eigenvector of the largest eigenvalue
    Lx = np.einsum("...ij,...j->...i", L[..., None, :, :], x)
    return np.einsum("...i,...i->...", np.conj(x), Lx)


def support(L: np.ndarray, directions: int = 180) -> np.ndarray:
    """Support function of phi(L), max Re(z e^{-j alpha}) over z in phi(L): (..., directions).

    The largest eigenvalue of the Hermitian part of e^{-j alpha} L (eigenvalues only, about twice
    as fast as :func:`numerical_range`). Exact at each sampled direction.
    """
    L = np.asarray(L, complex)
    alpha = 2 * np.pi * np.arange(directions) / directions
    La = np.exp(-1j * alpha)[:, None, None] * L[..., None, :, :]
    H = 0.5 * (La + np.conj(np.swapaxes(La, -1, -2)))
    return np.linalg.eigvalsh(H)[..., -1]


def symmetric_blocks(M: np.ndarray) -> np.ndarray:
    """(A - jB, A + jB) of M = [[A, B], [-B, A]] (..., 4, 4) -> (2, ..., 2, 2)."""
    A, B = M[..., :2, :2], M[..., :2, 2:]
    return np.stack([A - 1j * B, A + 1j * B])


def is_symmetric_loop(M: np.ndarray, rtol: float = 1e-9) -> bool:
    """True when every 4x4 matrix in M has the [[A, B], [-B, A]] structure."""
    A, B = M[..., :2, :2], M[..., :2, 2:]
    scale = np.max(np.abs(M)) or 1.0
    return bool(
        np.allclose(M[..., 2:, 2:], A, atol=rtol * scale) and np.allclose(M[..., 2:, :2], -B, atol=rtol * scale)
    )


def _ellipses(M: np.ndarray) -> tuple[np.ndarray, ...]:
    """(centre, semi-major a, semi-minor b, cos and sin of the major axis' angle; the last two
    with a trailing axis) of the elliptical ranges of 2x2 matrices M (..., 2, 2)."""
    M = np.asarray(M, complex)
    tr = M[..., 0, 0] + M[..., 1, 1]
    det = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    r = np.sqrt(tr * tr / 4 - det)
    l1, l2 = tr / 2 + r, tr / 2 - r
    c = tr / 2
    fro2 = np.sum(np.abs(M) ** 2, axis=(-1, -2))
    b = 0.5 * np.sqrt(np.maximum(fro2 - np.abs(l1) ** 2 - np.abs(l2) ** 2, 0.0))  # semi-minor
    f = np.abs(l1 - l2) / 2
    a = np.sqrt(f * f + b * b)  # semi-major
    e = l1 - l2  # major-axis direction
    ae = np.abs(e)
    cphi = np.where(ae > 0, e.real / np.where(ae > 0, ae, 1.0), 1.0)[..., None]
    sphi = np.where(ae > 0, e.imag / np.where(ae > 0, ae, 1.0), 0.0)[..., None]
    return c, a, b, cphi, sphi


def ellipse_support(M: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Support of the elliptical ranges of 2x2 matrices M (..., 2, 2) in the directions ``alpha``
    [rad] (..., D) (broadcast against M's leading axes): max Re(z e^{-j alpha}) over the range."""
    c, a, b, cphi, sphi = _ellipses(M)
    ca, sa = np.cos(alpha), np.sin(alpha)
    ux = ca * cphi + sa * sphi  # cos(alpha - phi)
    uy = sa * cphi - ca * sphi  # sin(alpha - phi)
    return (
        c.real[..., None] * ca
        + c.imag[..., None] * sa
        + np.sqrt((a * a)[..., None] * ux * ux + (b * b)[..., None] * uy * uy)
    )


def ellipse_range(M: np.ndarray, directions: int = 180) -> tuple[np.ndarray, np.ndarray]:
    """(support (..., d), boundary points (..., d)) of the elliptical ranges of 2x2 matrices M."""
    c, a, b, cphi, sphi = _ellipses(M)
    alpha = 2 * np.pi * np.arange(directions) / directions
    ca, sa = np.cos(alpha), np.sin(alpha)
    ux = ca * cphi + sa * sphi  # cos(alpha - phi)
    uy = sa * cphi - ca * sphi  # sin(alpha - phi)
    A2, B2 = (a * a)[..., None], (b * b)[..., None]
    n = np.sqrt(A2 * ux * ux + B2 * uy * uy)
    sup = c.real[..., None] * ca + c.imag[..., None] * sa + n
    safe = np.where(n > 0, n, 1.0)
    px, py = A2 * ux / safe, B2 * uy / safe
    pts = (c.real[..., None] + cphi * px - sphi * py) + 1j * (c.imag[..., None] + sphi * px + cphi * py)
    return sup, pts


def symmetric_hull(M4: np.ndarray, directions: int = 180) -> tuple[np.ndarray, np.ndarray]:
    """(support, boundary points) of the hull of the ranges of symmetric 4x4 loops M4 (V, ..., 4, 4).

    Equals :func:`hull_of_ranges` for matrices with the [[A, B], [-B, A]] structure.
    """
    blocks = symmetric_blocks(M4)  # (2, V, ..., 2, 2)
    blocks = blocks.reshape(-1, *blocks.shape[2:])  # (2V, ..., 2, 2)
    sup, pts = ellipse_range(blocks, directions)
    k = np.argmax(sup, axis=0)
    return np.take_along_axis(sup, k[None], axis=0)[0], np.take_along_axis(pts, k[None], axis=0)[0]


def hull_of_ranges(Ls: np.ndarray, directions: int = 180) -> np.ndarray:
    """Boundary of the convex hull of the numerical ranges of several matrices (Eq A3).

    ``Ls`` has shape (V, ..., N, N) (V vertex matrices); the hull equals the numerical range of
    their block-diagonal matrix, whose support in each direction is the largest support.
    """
    pts = numerical_range(Ls, directions)  # (V, ..., d)
    alpha = 2 * np.pi * np.arange(directions) / directions
    support = (pts * np.exp(-1j * alpha)).real  # projection on each direction
    best = np.argmax(support, axis=0)
    return np.take_along_axis(pts, best[None], axis=0)[0]
