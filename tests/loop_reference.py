"""The Lantto loop assembled independently with python-control, for checking co-simulation.

Written from Lantto's (1999) equations (Eq 3, Eq 8, Eq 34) without using ``components``; only the
numbers come from ``models/``.
"""

from __future__ import annotations

import control
import numpy as np
from scipy.linalg import matrix_balance

from amb_cosim import models

s = control.tf("s")
W = 2 * np.pi


def lp2(f, z):
    return (W * f) ** 2 / (s**2 + 2 * z * W * f * s + (W * f) ** 2)


def biq(fn, zn, fd, zd):
    return (s**2 + 2 * zn * W * fn * s + (W * fn) ** 2) / (s**2 + 2 * zd * W * fd * s + (W * fd) ** 2) * (fd / fn) ** 2


def eq34_plane():
    """Eq 34: per plane C = R(45) diag{C1, C2} R(-45), as a 2x2 state space."""
    C1 = lp2(350, 0.2) * (25000 * (1 + 1 / (0.15 * s)) + 55 * s / (0.00035 * s + 1)) * biq(700, 0.15, 600, 0.15)
    C2 = lp2(600, 0.25) * (22000 * (1 + 1 / (0.15 * s)) + 37 * s / (0.0001 * s + 1)) * biq(700, 0.25, 800, 0.2)
    c, sn = np.cos(np.pi / 4), np.sin(np.pi / 4)
    R1 = np.array([[c, sn], [-sn, c]])  # rotation by -45 deg
    R2 = np.array([[c, -sn], [sn, c]])  # rotation by +45 deg
    D = control.append(control.ss(C1), control.ss(C2))
    return control.ss([], [], [], R2) * D * control.ss([], [], [], R1)


def rotor_ss(omega: float, c0: float):
    """Eq 8 with the position stiffness -c0 B_b B_b^T; inputs F (1x,2x,1y,2y), outputs y (same order)."""
    d = models.load("lantto", "rotor")
    M, K, D = (np.diag(d[k]) for k in ("M", "K", "D"))
    G, Bb, Cs = np.array(d["G"]), np.array(d["B_b"]), np.array(d["C_S"])
    n = 4
    Z = np.zeros((n, n))
    Mt = np.block([[M, Z], [Z, M]])
    Kt = np.block([[K - c0 * Bb @ Bb.T, omega * D], [-omega * D, K - c0 * Bb @ Bb.T]])
    Dt = np.block([[D, omega * G], [-omega * G, D]])
    Bt = np.block([[Bb, np.zeros((n, 2))], [np.zeros((n, 2)), Bb]])
    Ct = np.block([[Cs, np.zeros((2, n))], [np.zeros((2, n)), Cs]])
    Mi = np.linalg.inv(Mt)
    A = np.block([[np.zeros((2 * n, 2 * n)), np.eye(2 * n)], [-Mi @ Kt, -Mi @ Dt]])
    B = np.vstack([np.zeros((2 * n, 4)), Mi @ Bt])
    C = np.hstack([Ct, np.zeros((4, 2 * n))])
    return control.ss(A, B, C, np.zeros((4, 4)))


def closed_loop(omega: float, gain: float = 1.0, controller=None, uncertainty=None):
    """Disturbance forces at the bearings (4) -> sensor displacements (4), Eq 3 actuator, Eq 34
    controller (or ``controller``: a 4x4 system y -> i_ref, i_ref = -controller y, channels 1x, 2x, 1y, 2y).

    ``uncertainty``: {"K_in": 4x4 real gain after the actuators, "lag_tau": [s] a first-order lag
    of each actuator, "K_out": the 4 sensor gains} (Lantto 1999, Fig 20); the outputs are then the
    true displacements times K_out (what the sensors report)."""
    a = models.load("lantto", "actuator")
    h_f0, c0, k_cf, L = a["linear"]["h_f0"], a["linear"]["c0"], a["supply"]["k_cf"], a["supply"]["L_dyn0"]
    u = uncertainty or {}
    Gb = control.ss(h_f0 * k_cf / (L * s + k_cf) / (u.get("lag_tau", 0.0) * s + 1))
    act = control.ss([], [], [], np.asarray(u.get("K_in", np.eye(4)))) * control.append(Gb, Gb, Gb, Gb)
    plane = eq34_plane()
    K = control.append(plane, plane) if controller is None else controller  # channels (1x, 2x) then (1y, 2y)
    R = control.ss([], [], [], np.diag(u.get("K_out", np.ones(4)))) * rotor_ss(omega, c0)
    return control.feedback(R, gain * act * K, sign=-1)


def pulse_response(
    omega: float,
    amplitude: float,
    duration: float,
    dt: float,
    t_end: float,
    gain: float = 1.0,
    controller=None,
    uncertainty=None,
    force=None,
):
    """Exact response of the continuous loop to a rectangular force pulse on Fd_1x (ZOH-exact);
    ``force(t)`` [N] in its place: that force, sampled at the steps and held over each."""
    cl = closed_loop(omega, gain, controller, uncertainty)
    # balance first: the tf -> ss conversion leaves entries spanning ~30 decades, and the
    # matrix exponential of the unbalanced 44-state loop is not accurate
    Ab, T = matrix_balance(cl.A, permute=False)
    d = np.diag(T)
    cl = control.ss(Ab, cl.B / d[:, None], cl.C * d[None, :], cl.D)
    cld = control.c2d(cl, dt, method="zoh")
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    u = np.zeros((4, n))
    if force is None:
        u[0, t < duration - dt / 2] = amplitude
    else:
        u[0] = [force(x) for x in t]
    res = control.forced_response(cld, T=t, U=u)
    return t, res.outputs
