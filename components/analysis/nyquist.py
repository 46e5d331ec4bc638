"""Generalized Nyquist diagram pieces (Lantto 1999 Sec 3.3, Appendix A).

* :func:`uncertainty_region` -- phi(K_in) of Eq A6-A7 / Fig A4 for an almost diagonal input
  gain: diagonal gains |k| in [k_min, k_max] with phase within +/- phase, cross-couplings
  (1,3), (3,1), (2,4), (4,2) up to ``cross`` times the smaller diagonal element. The region of
  1/k (a sector of an annulus, convexified) is widened by a circle of radius cross*|z| at every
  boundary point z (Fig A4). The forbidden region of the diagram is its negative.
* :func:`disjoint` -- separating-axis test between the numerical ranges and the forbidden region
  (both convex): robust stability when they never intersect and the nominal loop is stable.
  The unstructured diagram is conservative near a skew bending mode; Lantto (1999) switches to the
  structured version there (Eq 26, A16-A22; :mod:`structured`).
* :func:`s_circle`, :func:`t_circle` -- constant |S(l)| = |1/(1+l)| and |T(l)| = |l/(1+l)|
  curves of Eq A9 for drawing on the diagram.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull


def _hull(points: np.ndarray) -> np.ndarray:
    pts = np.column_stack([points.real, points.imag])
    h = ConvexHull(pts)
    v = pts[h.vertices]  # counter-clockwise for 2-D hulls
    return v[:, 0] + 1j * v[:, 1]


def uncertainty_region(
    k_min: float = 0.5, k_max: float = 1.5, phase_deg: float = 5.0, cross: float = 0.1, n: int = 64
) -> np.ndarray:
    """Boundary of phi(K_in) (counter-clockwise complex polygon)."""
    if not 0 < k_min <= k_max:
        raise ValueError("need 0 < k_min <= k_max")
    ph = np.radians(np.linspace(-phase_deg, phase_deg, n))
    mags = np.array([1.0 / k_max, 1.0 / k_min])
    base = _hull((mags[:, None] * np.exp(1j * ph)[None, :]).ravel())
    if cross <= 0:
        return base
    # densify the base boundary, then add a circle of radius cross*|z| around each point
    edge = densify(base, 16)
    circ = np.exp(2j * np.pi * np.arange(n) / n)
    return _hull((edge[:, None] + cross * np.abs(edge)[:, None] * circ[None, :]).ravel())


def densify(polygon: np.ndarray, per_edge: int = 8) -> np.ndarray:
    """Points along a closed polygon's edges (``per_edge`` per edge, the vertices included)."""
    a, b = polygon, np.roll(polygon, -1)
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)
    return (a[:, None] + (b - a)[:, None] * t[None, :]).ravel()


def forbidden_region(**kw) -> np.ndarray:
    """-phi(K_in): the region the numerical ranges must avoid (same arguments)."""
    return -uncertainty_region(**kw)


def disjoint(support_values: np.ndarray, region: np.ndarray) -> np.ndarray:
    """True where a numerical range misses the convex ``region`` (separating-axis test).

    ``support_values`` (..., D) is the range's support function at the D directions
    alpha_k = 2 pi k / D (see :func:`numerical_range.support`), D even. Disjoint when for some
    alpha the range's support plus the region's support in the opposite direction is negative.
    Exact supports make a found separation certain; missing one can only give a false alarm.
    """
    D = support_values.shape[-1]
    alpha = 2 * np.pi * np.arange(D) / D
    h_region_opposite = (region[None, :] * np.exp(-1j * (alpha[:, None] + np.pi))).real.max(axis=1)
    return np.any(support_values + h_region_opposite < 0.0, axis=-1)


def s_circle(s: float, n: int = 200) -> np.ndarray:
    """Points l with |1/(1+l)| = s: the circle |l + 1| = 1/s."""
    return -1.0 + np.exp(2j * np.pi * np.arange(n + 1) / n) / s


def t_circle(t: float, n: int = 200) -> np.ndarray:
    """Points l with |l/(1+l)| = t (an Apollonius circle; t = 1 is the line Re l = -1/2)."""
    if abs(t - 1.0) < 1e-12:
        return -0.5 + 1j * np.linspace(-10, 10, n + 1)
    c = -t * t / (t * t - 1.0)
    r = t / abs(t * t - 1.0)
    return c + r * np.exp(2j * np.pi * np.arange(n + 1) / n)


def polygon_from_support(h: np.ndarray) -> np.ndarray:
    """Boundary polygon (..., D) of a convex set from its support function at D directions.

    Vertex k is the intersection of the support lines of directions k and k+1 (an outer
    approximation that converges to the set as D grows).
    """
    D = h.shape[-1]
    a = 2 * np.pi * np.arange(D) / D
    a1, a2 = a, np.roll(a, -1)
    h1, h2 = h, np.roll(h, -1, axis=-1)
    det = np.sin(a2 - a1)
    x = (h1 * np.sin(a2) - h2 * np.sin(a1)) / det
    y = (h2 * np.cos(a1) - h1 * np.cos(a2)) / det
    return x + 1j * y


def eigenloci(L: np.ndarray) -> np.ndarray:
    """Characteristic loci: eigenvalues of L (F, N, N) ordered continuously over frequency -> (F, N).

    Each frequency's eigenvalues are matched to the previous ones by the assignment with the
    smallest total distance (N! permutations; N = 4 here).
    """
    from itertools import permutations

    ev = np.linalg.eigvals(L)
    n = ev.shape[1]
    perms = np.array(list(permutations(range(n))))
    out = np.empty_like(ev)
    out[0] = ev[0]
    for k in range(1, ev.shape[0]):
        cost = np.abs(ev[k][perms] - out[k - 1][None, :]).sum(axis=1)
        out[k] = ev[k][perms[np.argmin(cost)]]
    return out


def negative_real_crossings(f: np.ndarray, loci: np.ndarray) -> list[dict]:
    """Points where a characteristic locus crosses the negative real axis (linear interpolation).

    Returns [{"frequency": Hz, "value": Re < 0, "locus": index}] sorted by frequency. A crossing
    at x means a common gain factor of -1/x puts that locus through -1.
    """
    out = []
    for j in range(loci.shape[1]):
        z = loci[:, j]
        k = np.where((np.sign(z.imag[:-1]) != np.sign(z.imag[1:])) & (z.imag[:-1] != 0))[0]
        for i in k:
            t = z.imag[i] / (z.imag[i] - z.imag[i + 1])
            x = z.real[i] + t * (z.real[i + 1] - z.real[i])
            if x < 0:
                out.append({"frequency": float(f[i] + t * (f[i + 1] - f[i])), "value": float(x), "locus": int(j)})
    return sorted(out, key=lambda c: c["frequency"])


def ray_exit(h: np.ndarray, u: complex) -> float:
    """Largest t with t u in a convex set given by its support h (D directions): inf-safe.

    Returns nan when the ray {t u, t > 0} misses the set.
    """
    D = h.shape[-1]
    c = (u * np.exp(-2j * np.pi * np.arange(D) / D)).real
    pos, neg = c > 1e-12, c < -1e-12
    t_max = np.min(h[..., pos] / c[pos], axis=-1)
    t_min = np.max(h[..., neg] / c[neg], axis=-1) if neg.any() else 0.0
    t_min = np.maximum(t_min, 0.0)
    return np.where(t_max >= t_min, t_max, np.nan)
