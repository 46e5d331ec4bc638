"""Robust state feedback by LMIs (cvxpy with the Clarabel conic solver): one common Lyapunov
matrix over the vertices of a polytope of plants (Kim, Jung, Yang 2000, Eq 28-32).

For every vertex (A_i, B_i) the closed loop x' = (A_i + B_i K) x + B_w w, z = C_z x + D_w w must
satisfy the bounded-real lemma with X > 0, Y = K X (Eq 31):

    [[A_i X + X A_i' + B_i Y + Y' B_i' + 2 alpha X,  B_w,     X C_z'],
     [B_w',                                        -gamma I,  D_w'  ],
     [C_z X,                                        D_w,     -gamma I]]  < 0

so ||G_zw||_inf < gamma at every vertex (and every plant in their convex hull), with the
eigenvalues left of -alpha (decay rate). Optional amplitude limits: every initial state x0 of a
given list lies in the invariant ellipsoid x' X^-1 x <= 1 ([[1, x0'], [x0, X]] >= 0) and on it
each input stays within u_max ([[X, Y_j'], [Y_j, u_max^2]] >= 0) -- for motion from those initial
states without disturbance. K = Y X^-1 (Eq 32), u = K x.

The problem is solved in scaled units (states by their typical sizes, time in ``time_scale``,
inputs by ``input_scale``, w and z by ``w_scale``): the results do not depend on the scaling, but
the solver does (unscaled AMB models span 1e-7 to 1e7). gamma is minimized, then certified: the
reported gamma is the first value 1 % apart above the minimum at which the feasibility problem
solves to optimal (the minimum itself is often "optimal_inaccurate").
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LmiDesign:
    K: np.ndarray  # state-feedback gain, u = K x (unscaled units)
    gamma: float  # certified bound on ||G_zw||_inf over the polytope
    alpha: float  # [1/s] guaranteed decay rate
    iterations: int  # 1 % steps above the minimum until the certificate


def hinf_state_feedback(
    vertices,
    Bw,
    Cz,
    Dw,
    alpha: float = 0.0,
    u_max: float | None = None,
    initial_states=(),
    state_scale=None,
    input_scale: float = 1.0,
    time_scale: float = 1.0,
    w_scale: float = 1.0,
    gamma_max: float = 1e4,
) -> LmiDesign:
    """The state feedback of the module docstring for ``vertices`` [(A_i, B_i), ...]."""
    import cvxpy as cp

    n, m = vertices[0][1].shape
    s = np.ones(n) if state_scale is None else np.asarray(state_scale, float)
    T, Ti = np.diag(1 / s), np.diag(s)
    tau, us = time_scale, input_scale
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((m, n))
    g = cp.Variable(nonneg=True)
    nw, nz = Bw.shape[1], Cz.shape[0]
    cons = [X >> 1e-9 * np.eye(n)]
    for A, B in vertices:
        As, Bs, Bws, Czs = tau * T @ A @ Ti, tau * T @ B * us, tau * T @ Bw * w_scale, Cz @ Ti / w_scale
        M = As @ X + X @ As.T + Bs @ Y + Y.T @ Bs.T + 2 * alpha * tau * X
        blk = cp.bmat([[M, Bws, X @ Czs.T], [Bws.T, -g * np.eye(nw), Dw.T], [Czs @ X, Dw, -g * np.eye(nz)]])
        cons.append((blk + blk.T) / 2 << 0)
    for x0 in initial_states:
        x0s = (T @ np.asarray(x0, float))[:, None]
        cons.append(cp.bmat([[np.ones((1, 1)), x0s.T], [x0s, X]]) >> 0)
    if u_max is not None:
        for j in range(m):
            cons.append(cp.bmat([[X, Y[j : j + 1, :].T], [Y[j : j + 1, :], np.array([[(u_max / us) ** 2]])]]) >> 0)
    fixed = cp.Parameter(nonneg=True)

    def solve(objective, extra):
        prob = cp.Problem(objective, cons + extra)
        try:
            with warnings.catch_warnings():  # an inaccurate solution is judged by its status here
                warnings.simplefilter("ignore", UserWarning)
                prob.solve(solver="CLARABEL")
        except cp.error.SolverError:
            return None
        return prob.status

    # 1. minimize gamma (the solver may call its optimum inaccurate near the boundary) ...
    status = solve(cp.Minimize(g), [g <= gamma_max])
    if status not in ("optimal", "optimal_inaccurate"):
        raise ValueError(
            f"no state feedback meets the constraints with gamma <= {gamma_max:g} "
            f"(alpha = {alpha:g} 1/s, u_max = {u_max}): {status}"
        )
    # 2. ... then certify: the smallest gamma on a 1 % ladder above it that solves to optimal
    g_min, steps = float(g.value), 0
    while True:
        steps += 1
        fixed_value = g_min * (1.01**steps)
        if fixed_value > gamma_max:
            raise ValueError(f"gamma {g_min:g} could not be certified below {gamma_max:g}")
        fixed.value = fixed_value
        if solve(cp.Minimize(0), [g == fixed]) == "optimal":
            break
    return LmiDesign(K=us * Y.value @ np.linalg.inv(X.value) @ T, gamma=fixed_value, alpha=alpha, iterations=steps)
