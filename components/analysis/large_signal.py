"""Stability at large signal amplitudes (Lantto 1999 Sec 3.5, Eq 35, Fig 32).

With the amplifier saturated, the actuator's first-harmonic response is g_rel(a, w) times the
small-signal one. A limit cycle needs K L0 x = -x with K = diag of such factors; scaling the
numerical range phi(L0(jw)) by g_rel(a, w) tells whether -1 can be reached. For a common loop-gain
factor k, -1 lies in k g phi(L0) when -1/(k g) is in phi(L0): along the ray of direction -1/g the
set is left at radius r_max, so the smallest such gain is k = 1 / (|g| r_max). The small-signal
limit is the same with g = 1; a limit cycle is possible before small-signal instability when
some (a, w) needs a smaller k than that.
"""

from __future__ import annotations

import numpy as np

from .loop import LinearLoop
from .numerical_range import symmetric_hull
from .nyquist import ray_exit


def limit_cycle_gains(
    loop: LinearLoop, omega: float, freqs_hz: list[float], g_rel: np.ndarray, directions: int = 360
) -> np.ndarray:
    """k(a, w) = 1/(|g| r_max) for g_rel of shape (len(freqs), n_amplitudes); inf where unreachable."""
    w = 2 * np.pi * np.asarray(freqs_hz, float)
    L = loop.open_loop(omega, w, "input")[None]  # nominal K_out
    h, _ = symmetric_hull(L, directions)  # (F, D)
    out = np.full(g_rel.shape, np.inf)
    for i in range(len(w)):
        for j, g in enumerate(g_rel[i]):
            if not np.isfinite(g) or abs(g) == 0:
                continue
            r = ray_exit(h[i], -np.conj(g) / abs(g))  # direction of -1/g
            if np.isfinite(r) and r > 0:
                out[i, j] = 1.0 / (abs(g) * r)
    return out


def small_signal_limit(loop: LinearLoop, omega: float, freqs_hz: list[float], directions: int = 360) -> float:
    """Smallest common gain factor > 1 at which a (small-signal) numerical range reaches -1."""
    k = limit_cycle_gains(loop, omega, freqs_hz, np.ones((len(freqs_hz), 1)), directions)
    k = k[k > 1.0]
    return float(k.min()) if k.size else np.inf
