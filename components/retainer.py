"""Retainer (touchdown) bearings at the two magnet locations, as a contact force law.

The rotor's radial displacement at end k is r_k = (p_kx, p_ky) [m]. Contact when |r_k| >= c
(the radial clearance, from the machine's rotor data). The contact force on the rotor, returned in the
bearing-force channels 1x, 2x, 1y, 2y [N]:

    F_n = -(k_c (|r| - c) + d_c max(v_n, 0)) n,      n = r/|r|, v_n = v . n
    F_t = -mu |F_n| tanh(v_t / v_0) t,               t = n rotated +90 deg,
          v_t = v . t + Omega R  (rotor surface speed relative to the still retainer ring)

With k_c = 0 the model is off (no force); contact is still reported. A clearance of 0 means
no retainer: no contact, no force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RetainerBearings:
    clearance: float  # [m]     0 = no retainer
    radius: float  # [m]     rotor radius at the retainer (for the surface speed)
    stiffness: float = 0.0  # [N/m]   0 = contact not simulated, only reported
    damping: float = 0.0  # [N s/m] on the approaching normal velocity
    friction: float = 0.1  # [-]     Coulomb coefficient
    v0: float = 1e-3  # [m/s]   regularization of the friction sign

    def contact(self, p, v, omega: float) -> tuple[list[float], list[float]]:
        """(force per channel 1x, 2x, 1y, 2y [N], contact flag per end [1, 2])."""
        F = [0.0] * 4
        flags = [0.0, 0.0]
        if self.clearance <= 0.0:
            return F, flags
        for end in (0, 1):
            x, y = p[end], p[end + 2]
            r = math.hypot(x, y)
            if r < self.clearance:
                continue
            flags[end] = 1.0
            if self.stiffness <= 0.0:
                continue
            nx, ny = x / r, y / r
            vn = v[end] * nx + v[end + 2] * ny
            fn = self.stiffness * (r - self.clearance) + self.damping * max(vn, 0.0)
            vt = -v[end] * ny + v[end + 2] * nx + omega * self.radius
            ft = -self.friction * fn * math.tanh(vt / self.v0)
            F[end] += -fn * nx - ft * ny
            F[end + 2] += -fn * ny + ft * nx
        return F, flags
