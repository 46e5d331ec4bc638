"""A fixed-structure controller robust over a set of plants: the multivariable PD with a filtered
derivative, u = -(Kp + Kd s / (tau s + 1)) y, whose gains maximize the slowest closed-loop decay
rate over every plant of the set (the spectral abscissa, max Re of the poles, minimized).

The objective is not smooth; scipy's Nelder-Mead from ``trials`` seeded random starts is enough
for the few gains (2 p m for p outputs, m inputs). What the design guarantees is only what it
was given: the plants of the set; verify it on a finer grid of the uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def pd_matrices(Kp: np.ndarray, Kd: np.ndarray, tau: float):
    """(A, B, C, D) of u = -(Kp + Kd s / (tau s + 1)) y: states q with q' = (y - q) / tau."""
    Kp, Kd = np.atleast_2d(Kp), np.atleast_2d(Kd)
    p = Kp.shape[1]
    return -np.eye(p) / tau, np.eye(p) / tau, Kd / tau, -(Kp + Kd / tau)


def abscissa(plant, controller) -> float:
    """max Re of the poles of ``plant`` = (A, B, C) (u -> y) under ``controller`` = (Ak, Bk, Ck, Dk)."""
    A, B, C = plant
    Ak, Bk, Ck, Dk = controller
    Acl = np.block([[A + B @ Dk @ C, B @ Ck], [Bk @ C, Ak]])
    return float(np.max(np.linalg.eigvals(Acl).real))


@dataclass(frozen=True)
class RobustPd:
    Kp: np.ndarray
    Kd: np.ndarray
    tau: float
    abscissa: float  # [1/s] the slowest decay rate over the design set (negative: stable)

    def matrices(self):
        return pd_matrices(self.Kp, self.Kd, self.tau)


def robust_pd(plants: list, tau: float, trials: int = 20, seed: int = 0) -> RobustPd:
    """The PD of the module docstring for ``plants`` (each (A, B, C) from u to y)."""
    from scipy.optimize import minimize

    m, p = plants[0][1].shape[1], plants[0][2].shape[0]

    def worst(x):
        c = pd_matrices(x[: m * p].reshape(m, p), x[m * p :].reshape(m, p), tau)
        return max(abscissa(P, c) for P in plants)

    rng = np.random.default_rng(seed)
    best = None
    for _ in range(trials):
        r = minimize(
            worst,
            rng.normal(0.0, 1.0, 2 * m * p),
            method="Nelder-Mead",
            options={"maxiter": 4000, "xatol": 1e-6, "fatol": 1e-8},
        )
        if best is None or r.fun < best.fun:
            best = r
    return RobustPd(best.x[: m * p].reshape(m, p), best.x[m * p :].reshape(m, p), tau, float(best.fun))
