"""Lantto's worst-frequency H-infinity layout (1999, Sec 3.2, Fig 13) for one bearing axis.

The figure is missing from the text; its description fixes it:

* the rotor R(s) from the bearing force [N] to the position p [m] (Eq 15: 1/(m_r s^2 - c_r),
  Eq 19: plus v3/(m3 s^2 + d3 s + k3) with the first bending mode);
* w1, a position disturbance p_weight w1 on p (the "inertial force" part of Eq 16), and w2, a
  force disturbance F_max w2 at the rotor input (the bearing-force part; the text's W_w2 ~ G_flim
  approximated by F_max);
* z1 = W_z1 F_bcur, the bearing force weighted by the inverse of the dynamic force limit of Eq 6,
  G_flim(s) = omega_f F_max / (s + omega_f), with the small roll-off 1/(eps s + 1) that makes it
  proper: |z1| > 1 means amplifier saturation;
* z2 = p / p_weight: |z2| > 1 means a vibration larger than p_weight;
* the controller C from the measured p to the current reference i [A], F_bcur = h_f i (the
  amplifier block: the current stiffness; no amplifier lag, Eq 17 has none), negative feedback
  i = -C p.

Internally the plant is scaled (position in p_weight, force in F_max) for slycot's synthesis
(python-control's ``hinfsyn``); :func:`synthesize` returns C in A/m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Fig13:
    """The weights of Fig 13: p_weight [m], F_max [N], omega_f [rad/s] (force bandwidth, Eq 4),
    eps [s] (the roll-off on z1), h_f [N/A] (current stiffness)."""

    p_weight: float
    F_max: float
    omega_f: float
    eps: float
    h_f: float


def rotor_model(m_r: float, c_r: float, bending: tuple[float, float, float, float] | None = None):
    """(A, B, C) of R(s): force [N] -> position [m], Eq 15; ``bending`` = (m3 [kg], d3 [N s/m],
    k3 [N/m], v3) adds the modal term of Eq 19."""
    A, B, C = [[0.0, 1.0], [c_r / m_r, 0.0]], [[0.0], [1.0 / m_r]], [[1.0, 0.0]]
    A, B, C = np.array(A), np.array(B), np.array(C)
    if bending is not None:
        m3, d3, k3, v3 = bending
        A = np.block([[A, np.zeros((2, 2))], [np.zeros((2, 2)), np.array([[0.0, 1.0], [-k3 / m3, -d3 / m3]])]])
        B = np.vstack([B, [[0.0], [v3 / m3]]])
        C = np.hstack([C, [[1.0, 0.0]]])
    return A, B, C


def generalized_plant(rotor, w: Fig13):
    """The scaled Fig 13 plant, inputs [w1, w2, u], outputs [z1, z2, y] (y = p / p_weight, u the
    bearing force in F_max), as a python-control StateSpace."""
    import control

    Ar, Br, Cr = (np.asarray(M, float) for M in rotor)
    nr = Ar.shape[0]
    n = nr + 1  # the roll-off state of z1
    A, B, C, D = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((3, n)), np.zeros((3, 3))
    A[:nr, :nr] = Ar
    B[:nr, 1:2] = B[:nr, 2:3] = Br * w.F_max  # w2 and u are forces in F_max
    A[nr, nr], B[nr, 2] = -1 / w.eps, 1 / w.eps  # x_f = u / (eps s + 1)
    # z1 = (s + omega_f) / (omega_f (eps s + 1)) u = x_f + (u - x_f) / (omega_f eps)
    C[0, nr], D[0, 2] = 1 - 1 / (w.omega_f * w.eps), 1 / (w.omega_f * w.eps)
    C[1, :nr] = C[2, :nr] = Cr[0] / w.p_weight  # z2 = y = p / p_weight ...
    D[1, 0] = D[2, 0] = 1.0  # ... with the position disturbance w1
    return control.ss(A, B, C, D)


def synthesize(rotor, w: Fig13, tolerance: float = 0.01):
    """(gamma, C): the minimum H-infinity norm of Fig 13 (``control.hinfsyn``) and, as the text
    does ("when the minimum is obtained within 0.01 tolerance, the corresponding central
    controller is accepted"), the central controller at gamma + ``tolerance`` (slycot's sb10ad
    for a given gamma); C a StateSpace from p [m] to the current reference [A], i = -C p.

    (The controller at the minimum itself has a pole near infinity, 1e11-1e13 rad/s here, which
    spoils its zeros numerically; a hair above the minimum it is well conditioned.)"""
    import control
    from slycot import sb10ad

    P = generalized_plant(rotor, w)
    _, _, gamma, _ = control.hinfsyn(P, 1, 1)
    n, m, p = P.nstates, P.ninputs, P.noutputs
    Ak, Bk, Ck, Dk = sb10ad(n, m, p, 1, 1, gamma + tolerance, P.A, P.B, P.C, P.D, job=4)[1:5]
    scale = w.F_max / (w.h_f * w.p_weight)  # u [F_max] per y [p_weight] -> A per m
    return float(gamma), control.ss(Ak, Bk, -scale * Ck, -scale * Dk)


def drop_far(C, limit: float):
    """C as a TransferFunction without its poles and zeros beyond ``limit`` [rad/s], the DC gain
    kept (the text's "poles and zeros very far away from the origin" removed, Eq 17)."""
    import control

    z, p = C.zeros(), C.poles()
    z, p = z[np.abs(z) < limit], p[np.abs(p) < limit]
    tf = control.tf(np.real(np.poly(z)), np.real(np.poly(p)))
    dc = np.real(control.evalfr(C, 0j)) / np.real(control.evalfr(tf, 0j))
    return tf * dc


def _pair(r: complex) -> tuple[float, float]:
    """(frequency [Hz], damping ratio) of a complex pole or zero."""
    return float(abs(r) / (2 * np.pi)), float(-r.real / abs(r))


def factors(C) -> dict:
    """The text's reading of a reduced controller (Eq 17, 21): the DC gain ``kp`` [A/m], the
    derivative gain ``kd`` [A s/m] of the real zero (kp + kd s), and every complex pole or zero
    pair as (frequency [Hz], damping ratio), lowest first; real poles as frequencies [Hz]."""
    import control

    z, p = C.zeros(), C.poles()
    kp = float(np.real(control.evalfr(C, 0j)))
    real_z = z[np.abs(z.imag) < 1e-9].real
    return {
        "kp": kp,
        "kd": float(kp / -real_z[0]) if real_z.size == 1 else None,
        "pole_pairs": sorted(_pair(r) for r in p if r.imag > 1e-9),
        "zero_pairs": sorted(_pair(r) for r in z if r.imag > 1e-9),
        "real_poles_hz": sorted(float(-r.real / (2 * np.pi)) for r in p if abs(r.imag) < 1e-9),
    }
