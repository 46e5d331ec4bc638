"""Any discrete-time LTI controller, stepped sample by sample.

    x[k+1] = A x[k] + B u[k]
    y[k]   = gain (C x[k] + D u[k])

``u`` are the controller's inputs (for an AMB position controller the measured displacements
[m]) and ``y`` its outputs (e.g. current references [A]), in the units and sign convention of
the design it was made from: whatever the design's own ``C`` and ``D`` say (no sign is added
here). ``gain`` multiplies the output (a loop-gain factor, 1 = the design as given).
"""

from __future__ import annotations

import numpy as np


class DiscreteLti:
    """State-space controller with sample period ``Ts`` [s]."""

    def __init__(self, A, B, C, D, Ts: float, gain: float = 1.0):
        self.A, self.B, self.C, self.D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if self.A.shape != (n, n) or self.B.shape != (n, m) or self.C.shape != (p, n) or self.D.shape != (p, m):
            raise ValueError(
                f"inconsistent state-space shapes A {self.A.shape}, B {self.B.shape}, "
                f"C {self.C.shape}, D {self.D.shape}"
            )
        if not all(np.all(np.isfinite(M)) for M in (self.A, self.B, self.C, self.D)):
            raise ValueError("state-space matrices must be finite")
        if not Ts > 0:
            raise ValueError(f"sample period must be positive, got {Ts}")
        self.Ts = Ts
        self.gain = gain
        self.x = np.zeros(n)

    @property
    def feedthrough(self) -> np.ndarray:
        """(outputs x inputs) booleans: which output depends directly on which input (D != 0)."""
        return self.D != 0

    def output(self, u: np.ndarray) -> np.ndarray:
        return self.gain * (self.C @ self.x + self.D @ u)

    def update(self, u: np.ndarray) -> None:
        self.x = self.A @ self.x + self.B @ u

    def set_steady(self, u0: np.ndarray) -> None:
        """Put the state at the equilibrium for a constant input ``u0``: x = A x + B u0.

        Raises ValueError if there is none (an integrator driven by a nonzero ``u0``).
        """
        n = self.A.shape[0]
        b = self.B @ np.asarray(u0, float)
        x, *_ = np.linalg.lstsq(np.eye(n) - self.A, b, rcond=None)
        if np.max(np.abs((np.eye(n) - self.A) @ x - b), initial=0.0) > 1e-9 * max(1.0, np.max(np.abs(b), initial=0.0)):
            raise ValueError("the controller has no steady state for this input (integral action on a nonzero input)")
        self.x = x


def integral_state_feedback(F, G):
    """(A, B, C, D) of a state feedback with integral action (the integral-type servo of Kim,
    Jung, Yang 2000, Eq 19-21): states v, the integrated error [unit of y times s]; inputs
    [x (n), y (p), r (p)]; output u = F x + G v with v' = r - y. (A controller written
    u = -K x - K_i int(r - y) has F = -K, G = -K_i.)"""
    F, G = np.atleast_2d(np.asarray(F, float)), np.atleast_2d(np.asarray(G, float))
    m, n = F.shape
    p = G.shape[1]
    if G.shape[0] != m:
        raise ValueError(f"F has {m} rows (inputs of the plant), G {G.shape[0]}")
    B = np.hstack([np.zeros((p, n)), -np.eye(p), np.eye(p)])
    return np.zeros((p, p)), B, G, np.hstack([F, np.zeros((m, 2 * p))])


def realize_tf(num, den):
    """(A, B, C, D) of a p x m transfer-function matrix (``num[i][j]``, ``den[i][j]``: coefficients,
    highest power first): every nonzero entry realized on its own (scipy's tf2ss), y_i = sum_j
    G_ij u_j. Not minimal for dynamics shared between entries; needs no slycot."""
    from scipy.signal import tf2ss

    p, m = len(num), len(num[0])
    parts = []
    for i in range(p):
        for j in range(m):
            if np.any(np.asarray(num[i][j], float)):
                A, B, C, D = (np.atleast_2d(x) for x in tf2ss(num[i][j], den[i][j]))
                parts.append((i, j, A if A.size else np.zeros((0, 0)), B.reshape(-1, 1), C.reshape(1, -1), D))
    n = sum(part[2].shape[0] for part in parts)
    A, B, C, D = np.zeros((n, n)), np.zeros((n, m)), np.zeros((p, n)), np.zeros((p, m))
    k = 0
    for i, j, Ai, Bi, Ci, Di in parts:
        r = Ai.shape[0]
        A[k : k + r, k : k + r], B[k : k + r, j : j + 1], C[i : i + 1, k : k + r] = Ai, Bi, Ci
        D[i, j] += Di[0, 0]
        k += r
    return A, B, C, D
