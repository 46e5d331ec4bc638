"""Stability margins of the linear loop: common gain range, sensor-error vertices, sensitivity.

``gain_range`` finds the interval of a common loop-gain factor g (K_in = g I) around 1 for which
all closed-loop poles are in the left half plane, by a logarithmic scan and bisection of the
boundaries. With sensor-sensitivity errors the range is the intersection over the vertices of
K_out = diag(s1, s2, s1, s2), s_k in {1 - e, 1 + e} (Sec 3.3: the one-end x and y sensors share
their error).

Sensitivity zones: the peak of the largest singular value of S = (I + L)^-1, graded with the
boundaries commonly cited from ISO 14839-3 (2006) for AMB rotors: zone A below 3 (9.5 dB), B
below 4 (12 dB), C below 5 (14 dB), D above.
"""

from __future__ import annotations

import itertools

import numpy as np

from .loop import LinearLoop

ISO_14839_3 = (("A", 3.0), ("B", 4.0), ("C", 5.0))


def sensor_vertices(error: float) -> list[np.ndarray]:
    """K_out vertices diag(s1, s2, s1, s2) for a relative sensor-sensitivity error."""
    if error == 0:
        return [np.eye(4)]
    out = []
    for s1, s2 in itertools.product((1 - error, 1 + error), repeat=2):
        out.append(np.diag([s1, s2, s1, s2]))
    return out


def gain_range(
    loop: LinearLoop,
    omega: float,
    sensor_error: float = 0.0,
    g_min: float = 0.02,
    g_max: float = 50.0,
    tol: float = 1e-3,
) -> tuple[float, float]:
    """(g_low, g_high): the stable interval of the common gain factor containing 1.

    Returns (nan, nan) if the loop is unstable at g = 1 for some vertex.
    """
    verts = sensor_vertices(sensor_error)

    def stable(g: float) -> bool:
        return all(loop.is_stable(omega, g, K_out=K) for K in verts)

    if not stable(1.0):
        return (np.nan, np.nan)

    def edge(inside: float, outside: float) -> float:
        while abs(np.log(outside / inside)) > tol:
            mid = np.sqrt(inside * outside)
            if stable(mid):
                inside = mid
            else:
                outside = mid
        return inside

    def scan(g_end: float) -> float:
        """Walk a log grid from 1 towards g_end; refine the first stability change."""
        prev = 1.0
        for g in np.geomspace(1.0, g_end, 25)[1:]:
            if not stable(g):
                return edge(prev, g)
            prev = g
        return g_end

    return (float(scan(g_min)), float(scan(g_max)))


def per_end_map(
    loop: LinearLoop, omega: float, k1: np.ndarray, k2: np.ndarray, K_outs: list[np.ndarray] | None = None
) -> np.ndarray:
    """Stability over per-end gains (Fig 30): K_in = diag(k1, k2, k1, k2); bool (len(k1), len(k2)).

    With ``K_outs`` (e.g. :func:`sensor_vertices`) a point is stable only if it is for every K_out.
    """
    Ks = K_outs or [np.eye(4)]
    out = np.zeros((len(k1), len(k2)), bool)
    for i, a in enumerate(k1):
        for j, b in enumerate(k2):
            out[i, j] = all(loop.is_stable(omega, 1.0, K_in=np.diag([a, b, a, b]), K_out=K) for K in Ks)
    return out


def sensitivity(loop, omega: float, w, cut: str, gain: float = 1.0) -> np.ndarray:
    """The sensitivity S = (I + gain L)^-1 (len(w) x 4 x 4) of ``loop`` at speed ``omega``
    [rad/s], cut at the plant ``input`` or ``output``, at each of ``w`` [rad/s]."""
    return np.linalg.inv(np.eye(4) + gain * loop.open_loop(omega, np.atleast_1d(np.asarray(w, float)), cut))


def sensitivity_sigma(loop, omega: float, w, cut: str, gain: float = 1.0) -> np.ndarray:
    """The largest singular value of :func:`sensitivity` at each of ``w`` [rad/s]."""
    return np.linalg.svd(sensitivity(loop, omega, w, cut, gain), compute_uv=False)[:, 0]


def sensitivity_peak(
    loop, omega: float, w: np.ndarray, cut: str, gain: float = 1.0, sigma: np.ndarray | None = None
) -> tuple[float, float]:
    """(peak, frequency [Hz]) of :func:`sensitivity_sigma` on the grid ``w`` [rad/s] (``sigma``:
    its values there, when already known), refined between its points by :func:`refined_peak` (a
    lightly damped mode's peak is narrower than any grid)."""
    w = np.asarray(w, float)
    return refined_peak(
        lambda f: float(sensitivity_sigma(loop, omega, 2 * np.pi * f, cut, gain)[0]),
        w / (2 * np.pi),
        values=sensitivity_sigma(loop, omega, w, cut, gain) if sigma is None else sigma,
    )


def refined_peak(sigma, f: np.ndarray, tops: int = 3, values: np.ndarray | None = None) -> tuple[float, float]:
    """(peak, frequency [Hz]) of a frequency response ``sigma(f)`` [f in Hz]: its largest value on
    the grid ``f`` (``values``: sigma there, when already known) refined by a bounded search
    (scipy's ``minimize_scalar`` over log f) between the neighbours of each of the ``tops``
    largest local maxima of the grid (a lightly damped mode's peak is far narrower than any grid)."""
    from scipy.optimize import minimize_scalar

    f = np.asarray(f, float)
    v = np.array([sigma(x) for x in f]) if values is None else np.asarray(values, float)
    inner = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    best = int(np.argmax(v))
    peak, at = float(v[best]), float(f[best])
    for k in inner[np.argsort(v[inner])[::-1][:tops]]:
        res = minimize_scalar(
            lambda x: -sigma(np.exp(x)),
            bounds=(np.log(f[k - 1]), np.log(f[k + 1])),
            method="bounded",
            options={"xatol": 1e-7},
        )
        if -res.fun > peak:
            peak, at = float(-res.fun), float(np.exp(res.x))
    return peak, at


def iso_zone(peak: float) -> str:
    """ISO 14839-3 zone of a peak sensitivity (see the module docstring for the boundaries)."""
    for zone, limit in ISO_14839_3:
        if peak < limit:
            return zone
    return "D"
