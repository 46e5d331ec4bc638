"""Campbell diagram: closed-loop and free-free whirl frequencies and damping versus speed.

A mode with eigenvalue s = sigma + j w (w > 0) and sensor-motion eigenvector (X, Y) at each
end whirls forward (with the rotation, from +x towards +y) when |X + jY| > |X - jY| summed
over both ends: then x + j y ~ e^{+jwt}. At rest the x and y modes coincide and are "planar".
"""

from __future__ import annotations

import numpy as np

from .loop import LinearLoop


def _whirl(y: np.ndarray) -> str:
    """forward / backward, or planar when neither dominates (e.g. x/y-degenerate modes at rest)."""
    X, Y = y[[0, 1]], y[[2, 3]]
    fwd = np.sum(np.abs(X + 1j * Y) ** 2)
    bwd = np.sum(np.abs(X - 1j * Y) ** 2)
    if max(fwd, bwd) < 1.5 * min(fwd, bwd):
        return "planar"
    return "forward" if fwd > bwd else "backward"


def modes(A: np.ndarray, Cy: np.ndarray, f_max: float) -> list[dict]:
    """Oscillating modes of x' = A x below f_max [Hz]: frequency [Hz], damping ratio, whirl."""
    lam, V = np.linalg.eig(A)
    out = []
    osc = (lam.imag > 1e-3 * np.abs(lam)) & (lam.imag > 2 * np.pi * 0.1) & (lam.imag < 2 * np.pi * f_max)
    for k in np.where(osc)[0]:
        s = lam[k]
        out.append(
            {
                "frequency": float(s.imag / (2 * np.pi)),
                "damping": float(-s.real / abs(s)),
                "real": float(s.real),
                "whirl": _whirl(Cy @ V[:, k]),
            }
        )
    return sorted(out, key=lambda m: m["frequency"])


def campbell(loop: LinearLoop, speeds_hz: np.ndarray, f_max: float = 1500.0) -> dict:
    """{"speeds": [...], "closed_loop": [[modes] per speed], "free_free": [[modes] per speed]}."""
    nr = 4 * loop.rotor.n
    Cy = loop.rotor.output_matrices()["y"]
    res = {"speeds": [float(s) for s in speeds_hz], "closed_loop": [], "free_free": []}
    for f in speeds_hz:
        om = 2 * np.pi * f
        A = loop.closed_loop_matrix(om)
        Ccl = np.hstack([Cy, np.zeros((4, A.shape[0] - nr))])
        res["closed_loop"].append(modes(A, Ccl, f_max))
        Af, _ = loop.rotor.state_space(om)
        res["free_free"].append(modes(Af, Cy, f_max))
    return res
