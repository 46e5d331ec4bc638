"""Numerical range (field of values) of square complex matrices, vectorized (Appendix A).

phi(L) = {x^H L x : x^H x = 1} is convex and contains the eigenvalues. Its support in the
direction alpha is the largest eigenvalue of the Hermitian part of e^{-j alpha} L
(Eq A1-A2, Fig A2); the eigenvector x gives the boundary point x^H L x.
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
    rot = np.exp(-1j * alpha)[:, None, None]                   # (d, 1, 1)
    La = rot * L[..., None, :, :]                              # (..., d, N, N)
    H = 0.5 * (La + np.conj(np.swapaxes(La, -1, -2)))
    _, vecs = np.linalg.eigh(H)
    x = vecs[..., :, -1]                                       # eigenvector of the largest eigenvalue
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


def hull_of_ranges(Ls: np.ndarray, directions: int = 180) -> np.ndarray:
    """Boundary of the convex hull of the numerical ranges of several matrices (Eq A3).

    ``Ls`` has shape (V, ..., N, N) (V vertex matrices); the hull equals the numerical range of
    their block-diagonal matrix, whose support in each direction is the largest support.
    """
    pts = numerical_range(Ls, directions)                      # (V, ..., d)
    alpha = 2 * np.pi * np.arange(directions) / directions
    support = (pts * np.exp(-1j * alpha)).real                 # projection on each direction
    best = np.argmax(support, axis=0)
    return np.take_along_axis(pts, best[None], axis=0)[0]
