"""Ackermann's design in the gain space (J. Ackermann, "A Robust Control System Design", 1979).

For a single-input plant (A, b), continuous or discrete, and the state feedback u = -k' x:

* Eq 11: k' = e' P(A), e' the last row of R^-1, R = [b, A b, ..., A^(n-1) b], P the desired
  closed-loop characteristic polynomial (python-control's ``acker`` computes this);
* Eq 16: the same as a linear map k' = p' E with p' = [p_0 ... p_(n-1) 1] (the coefficients of P,
  lowest power first) and the (n+1) x n matrix E = [e'; e' A; ...; e' A^n] -- evaluated once per
  plant, each trial design is then one vector-matrix product;
* the region of gains whose eigenvalues lie in a circle crossing the real axis at tau_1 < tau_2
  has as its convex hull the polyhedron with the n + 1 vertices p' E of the polynomials with all
  zeros in {tau_1, tau_2} (Sec 2, after Fam and Meditch); for n = 2 and the unit circle that is
  the stability triangle of Fig 4;
* the most wordlength-robust gain (Sec 3): the centre of the largest axis-parallel hypercube
  inside that region, a linear programme over its facets (``scipy.optimize.linprog``).
"""

from __future__ import annotations

import itertools

import numpy as np


def e_matrix(A, b) -> np.ndarray:
    """E of Eq 16, (n + 1) x n; raises ValueError if (A, b) is not controllable."""
    A = np.atleast_2d(np.asarray(A, float))
    b = np.asarray(b, float).reshape(-1, 1)
    n = A.shape[0]
    R = np.hstack([np.linalg.matrix_power(A, i) @ b for i in range(n)])
    if np.linalg.matrix_rank(R) < n:
        raise ValueError("(A, b) is not controllable: R = [b, Ab, ..] is singular")
    e = np.linalg.solve(R.T, np.eye(n)[:, -1])  # e' R = [0 .. 0 1]: the last row of R^-1
    return np.vstack([e @ np.linalg.matrix_power(A, i) for i in range(n + 1)])


def gains(E: np.ndarray, poly) -> np.ndarray:
    """k' = p' E (Eq 16) for the monic polynomial ``poly`` (coefficients highest power first, as
    numpy's ``poly`` returns them)."""
    p = np.asarray(poly, float)
    if p[0] != 1.0 or p.size != E.shape[0]:
        raise ValueError(f"need a monic polynomial of degree {E.shape[0] - 1}, got {poly}")
    return p[::-1] @ E


def circle_region_vertices(E: np.ndarray, tau_1: float, tau_2: float) -> np.ndarray:
    """The n + 1 vertices (rows) in gain space of the region whose eigenvalues lie in the circle
    through tau_1 and tau_2 on the real axis: P(z) = (z - tau_1)^j (z - tau_2)^(n - j), j = n .. 0."""
    n = E.shape[1]
    return np.array([gains(E, np.poly([tau_1] * j + [tau_2] * (n - j))) for j in range(n, -1, -1)])


def largest_cube(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre, half side) of the largest axis-parallel hypercube inside the simplex with these
    n + 1 ``vertices`` (rows): maximize d subject to a_i' c + d |a_i|_1 <= b_i over its facets."""
    from scipy.optimize import linprog

    V = np.asarray(vertices, float)
    n = V.shape[1]
    inside = V.mean(axis=0)
    A_ub, b_ub = [], []
    for facet in itertools.combinations(range(n + 1), n):
        P = V[list(facet)]
        # the facet's hyperplane a' k = beta through its n vertices, oriented away from the centroid
        M = np.hstack([P, -np.ones((n, 1))])
        a_beta = np.linalg.svd(M)[2][-1]
        a, beta = a_beta[:n], a_beta[n]
        if a @ inside > beta:
            a, beta = -a, -beta
        A_ub.append(np.append(a, np.abs(a).sum()))
        b_ub.append(beta)
    res = linprog(
        np.append(np.zeros(n), -1.0), A_ub=np.array(A_ub), b_ub=np.array(b_ub), bounds=[(None, None)] * n + [(0, None)]
    )
    if not res.success:
        raise ValueError(f"no cube fits: {res.message}")
    return res.x[:n], float(res.x[n])
