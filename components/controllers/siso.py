"""SISO controller transfer functions built from named factors (s in rad/s, f in Hz).

Factors (as in ``models/<machine>/controllers.toml``):

* ``lowpass2``  w^2 / (s^2 + 2 zeta w s + w^2)
* ``pid``       kp (1 + 1/(ti s)) + kd s / (td s + 1)
* ``biquad``    (s^2 + 2 zeta_num wn s + wn^2) / (s^2 + 2 zeta_den wd s + wd^2) * (wd/wn)^2
* ``lag``       1 / (tau s + 1)

Each factor is realized as a small state space (scipy.signal.tf2ss) and the factors are connected
in series; this
keeps the realization well conditioned (a single polynomial of degree 8 with coefficients up
to 1e30 would not be).
"""

from __future__ import annotations

from math import pi

import numpy as np
from scipy.linalg import matrix_balance
from scipy.signal import tf2ss

StateSpace = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def factor_tf(f: dict) -> tuple[list[float], list[float]]:
    """(num, den) of one factor."""
    k = f["kind"]
    if k == "lowpass2":
        w = 2 * pi * f["f"]
        return [w * w], [1.0, 2 * f["zeta"] * w, w * w]
    if k == "pid":
        kp, ti, kd, td = f["kp"], f["ti"], f["kd"], f["td"]
        # kp + kp/(ti s) + kd s/(td s + 1) over the common denominator ti s (td s + 1)
        num = np.polyadd(
            np.polyadd(kp * ti * np.array([td, 1.0, 0.0]), kp * np.array([td, 1.0])),
            kd * ti * np.array([1.0, 0.0, 0.0]),
        )
        return list(num), [ti * td, ti, 0.0]
    if k == "biquad":
        wn, wd = 2 * pi * f["f_num"], 2 * pi * f["f_den"]
        g = (wd / wn) ** 2
        return [g, g * 2 * f["zeta_num"] * wn, g * wn * wn], [1.0, 2 * f["zeta_den"] * wd, wd * wd]
    if k == "lag":
        return [1.0], [f["tau"], 1.0]
    raise ValueError(f"unknown controller factor kind {k!r} (known: lowpass2, pid, biquad, lag)")


def series(a: StateSpace, b: StateSpace) -> StateSpace:
    """b after a (u -> a -> b -> y).

    python-control's ``series`` does this, but this module also runs inside our FMUs, whose
    host needs only numpy and scipy, and scipy.signal has no state-space series connection.
    """
    A1, B1, C1, D1 = a
    A2, B2, C2, D2 = b
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = A1
    A[n1:, :n1] = B2 @ C1
    A[n1:, n1:] = A2
    B = np.vstack([B1, B2 @ D1])
    C = np.hstack([D2 @ C1, C2])
    return A, B, C, D2 @ D1


def siso_state_space(factors: list[dict]) -> StateSpace:
    """Continuous state space of the product of ``factors``, diagonally balanced.

    Balancing (a diagonal similarity transform) evens out the row and column norms, which
    span many decades here (w^2 ~ 1e7); discretization at large sample periods needs it.
    """
    if not factors:
        raise ValueError("a controller needs at least one factor")
    A, B, C, D = tf2ss(*factor_tf(factors[0]))
    for f in factors[1:]:
        A, B, C, D = series((A, B, C, D), tf2ss(*factor_tf(f)))
    Ab, T = matrix_balance(A, permute=False)  # Ab = T^-1 A T, T diagonal
    d = np.diag(T)
    return Ab, B / d[:, None], C * d[None, :], D


def frequency_response(factors: list[dict], w: np.ndarray) -> np.ndarray:
    """Complex response of the product of factors at angular frequencies ``w`` [rad/s]."""
    s = 1j * np.asarray(w, float)
    out = np.ones_like(s)
    for f in factors:
        num, den = factor_tf(f)
        out = out * np.polyval(num, s) / np.polyval(den, s)
    return out
