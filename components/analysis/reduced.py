"""Rotation-matrix diagonalization of the rigid rotor and reduced SISO models (Eq 29-31)."""

from __future__ import annotations

from dataclasses import dataclass
from math import atan, atan2, degrees

import numpy as np

from ..controllers.position import rotation
from ..rotor import RotorModel


def high_frequency_asymptote(model: RotorModel) -> np.ndarray:
    """R_high = C_S2 M_rot2^-1 B_b2 (Eq 29, Eq 32), rigid-body modes only [1/kg]."""
    return model.C_S[:, :2] @ np.diag(1.0 / model.M[:2]) @ model.B_b[:2, :]


def rotation_angles(model: RotorModel) -> tuple[float, float]:
    """(alpha1, alpha2) [deg] making R_R1 R_high R_R2 diagonal (Eq 29), the branch near -/+45 deg."""
    (r11, r12), (r21, r22) = high_frequency_asymptote(model)
    s = atan2(r12 - r21, r11 + r22)  # alpha1 + alpha2
    d = atan((r12 + r21) / (r22 - r11))  # alpha1 - alpha2 (mod pi)
    if d > 0:
        d -= np.pi
    return degrees((s + d) / 2), degrees((s - d) / 2)


@dataclass(frozen=True)
class ReducedModels:
    """R_k(s) = 1/(m_rk s^2 - c_rk) + sum_n v_nrk/(m_n s^2 + d_n s + k_n), k = 1, 2 (Eq 30)."""

    m_r: tuple[float, float]  # reduced masses [kg]
    c_r: tuple[float, float]  # reduced position stiffnesses [N/m]
    v: np.ndarray  # (2, n) reduced influence factors (rigid columns zero)


def reduced_models(model: RotorModel, c0: float, alpha1_deg: float, alpha2_deg: float) -> ReducedModels:
    """Eq 31 for the given rotation angles and nominal position stiffness ``c0`` [N/m]."""
    R1, R2 = rotation(alpha1_deg), rotation(alpha2_deg)
    Cs2, Bb2 = model.C_S[:, :2], model.B_b[:2, :]
    Mh = R1 @ high_frequency_asymptote(model) @ R2
    Kl = np.linalg.inv(R1 @ Cs2 @ np.linalg.inv(Bb2 * c0 @ Bb2.T) @ Bb2 @ R2)
    RC, BR = R1 @ model.C_S, model.B_b @ R2
    v = np.zeros((2, model.n))
    for n in range(2, model.n):
        v[0, n] = RC[0, n] * BR[n, 0]
        v[1, n] = RC[1, n] * BR[n, 1]
    return ReducedModels(m_r=(1 / Mh[0, 0], 1 / Mh[1, 1]), c_r=(Kl[0, 0], Kl[1, 1]), v=v)
