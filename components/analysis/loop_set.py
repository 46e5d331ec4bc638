"""One controller against a set of loops: the figures of every point of an uncertainty set, fast
enough to evaluate thousands of candidate designs.

A point is a :class:`LinearLoop` (its rotor, actuator with force factors, x-y coupling and
eddy-current lag, its sensor gains) at its speed ``omega`` [rad/s] and controller gain. What the
controller sees, K_out R K_in K_act G_b(jw) (:meth:`LinearLoop.output_plant`), does not depend
on the controller: it is computed once per point on the frequency grid ``w`` [rad/s], and each
candidate costs one controller response, a batched 4x4 product and SVD per frequency and point,
and one eigenvalue problem per point and gain factor. Cut at the sensors, as the sweep's
analysis and ``analyze``'s output sensitivity: S = (I + g L_out)^-1.

The grid values are what a search compares; the reported figures of a design are those of
:func:`..margins.sensitivity_peak` and :func:`..margins.gain_range` (the peak refined between
grid points), the same functions ``analyze`` uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..controllers.position import ControllerDesign
from .loop import LinearLoop


@dataclass
class LoopSet:
    """The loops of a set of points (``gains``: each point's controller gain, ``omegas`` [rad/s])
    and the frequency grid ``w`` [rad/s] of the sensitivity figures."""

    loops: list[LinearLoop]
    omegas: list[float]
    gains: list[float]
    w: np.ndarray
    _seen: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        if not (len(self.loops) == len(self.omegas) == len(self.gains)) or not self.loops:
            raise ValueError("a loop set needs as many speeds and gains as loops, and at least one loop")
        self.w = np.asarray(self.w, float)
        self._seen = np.stack([lp.output_plant(om, self.w) for lp, om in zip(self.loops, self.omegas)])

    def __len__(self) -> int:
        return len(self.loops)

    def sensitivity_sigma(self, design: ControllerDesign, gain: float = 1.0) -> np.ndarray:
        """sigma_max(S(jw)) (points, len(w)) at ``gain`` times each point's controller gain."""
        C = design.frequency_response(self.w)
        g = gain * np.asarray(self.gains, float)[:, None, None, None]
        M = np.eye(4) + g * (self._seen @ C[None])
        return 1.0 / np.linalg.svd(M, compute_uv=False)[..., -1]

    def sensitivity_peaks(self, design: ControllerDesign, gain: float = 1.0, floor: float = 2.2) -> np.ndarray:
        """(peak, index into ``w``) per point of sigma_max(S) on the grid, (points, 2): exact where
        the peak is at least ``floor``; below it an upper bound (the Frobenius norm of S, which
        is at most 2 sigma_max for 4x4 and at least sigma_max, decides where the SVD is needed)."""
        C = design.frequency_response(self.w)
        g = gain * np.asarray(self.gains, float)[:, None, None, None]
        S = np.linalg.inv(np.eye(4) + g * (self._seen @ C[None]))
        value = np.sqrt(np.einsum("pkij,pkij->pk", S.real, S.real) + np.einsum("pkij,pkij->pk", S.imag, S.imag))
        big = value >= floor
        if big.any():
            value[big] = np.linalg.svd(S[big], compute_uv=False)[:, 0]
        at = np.argmax(value, axis=1)
        return np.stack([value[np.arange(len(at)), at], at], axis=1)

    def poles(self, design: ControllerDesign, gain: float = 1.0) -> list[np.ndarray]:
        """Closed-loop poles [rad/s] of each point at ``gain`` times its controller gain."""
        mats = [
            lp.with_controller(design).closed_loop_matrix(om, gain * g)
            for lp, om, g in zip(self.loops, self.omegas, self.gains)
        ]
        shapes: dict[tuple, list[int]] = {}
        for k, m in enumerate(mats):
            shapes.setdefault(m.shape, []).append(k)
        out: list[np.ndarray] = [np.empty(0)] * len(mats)
        for ks in shapes.values():  # points of one size in one batched call
            for k, p in zip(ks, np.linalg.eigvals(np.stack([mats[k] for k in ks]))):
                out[k] = p
        return out


def controller_gain(design: ControllerDesign, w: np.ndarray) -> float:
    """The controller's largest gain sigma_max(C(jw)) over ``w`` [rad/s] [A/m]: how much sensor
    noise above the bandwidth reaches the amplifiers."""
    return float(np.linalg.svd(design.frequency_response(w), compute_uv=False)[:, 0].max())
