"""Discrete-time position controller for the 4 AMB channels (order 1x, 2x, 1y, 2y).

Structures (Lantto 1999):

* ``decentralized`` (Eq 18, Eq 20): the same SISO controller C in every channel.
* ``rotation`` (Eq 34): per plane (x and y alike) C = R_R2 diag{C1, C2} R_R1 with
  R(alpha) = [[cos a, -sin a], [sin a, cos a]], R_R1 = R(alpha1) acting on the sensor pair
  (end 1, end 2), R_R2 = R(alpha2) producing the current pair.
* ``ss``: any continuous 4x4 design given by its matrices A, B, C, D (e.g. from an H-infinity or
  mu synthesis elsewhere).
* ``tf``: transfer functions ``num``/``den`` (coefficients, highest power first): one SISO pair
  used in every channel, or 4x4 nested lists (output channel, input channel); realized entry by
  entry (scipy), not minimal for shared dynamics.

Input y [m] (sensor displacements), output i_ref = -gain * C y [A] (negative feedback).
The continuous design is discretized at the sample period Ts by ``method`` (``tustin``,
default, or ``zoh``, any :func:`scipy.signal.cont2discrete` method).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from math import cos, radians, sin

import numpy as np
from scipy.linalg import block_diag
from scipy.signal import cont2discrete

from .lti import realize_tf
from .siso import StateSpace, frequency_response, siso_state_space


def rotation(alpha_deg: float) -> np.ndarray:
    """2x2 rotation matrix of Eq 29."""
    a = radians(alpha_deg)
    return np.array([[cos(a), -sin(a)], [sin(a), cos(a)]])


@dataclass(frozen=True)
class ControllerDesign:
    """A controller design as read from ``controllers.toml``."""

    name: str
    structure: str  # "decentralized" or "rotation"
    blocks: tuple[list[dict], ...]  # (C,) or (C1, C2)
    alpha1_deg: float = 0.0
    alpha2_deg: float = 0.0
    amplifier_lag_tau: float = 0.0  # [s] lag Lantto's (1999) formula included (Eq 18/20), removed from blocks
    matrices: StateSpace | None = None  # ``ss`` and ``tf`` designs: the continuous 4x4 realization

    @classmethod
    def from_dict(cls, name: str, d: dict) -> ControllerDesign:
        """From one table of ``controllers.toml``.

        A design with ``includes_amplifier_lag = true`` (Eq 18, Eq 20) ends with the current
        loop's lag factor, which belongs to the actuator: it is removed here, so the
        controller that runs next to an actuator model does not count it twice, and kept as
        :attr:`amplifier_lag_tau` for comparison with Lantto's (1999) transfer functions.
        """
        st = d.get("structure", "decentralized")
        if st in ("ss", "tf"):
            mats = _ss_design(name, d) if st == "ss" else _tf_design(name, d)
            return cls(name=name, structure=st, blocks=(), matrices=mats)
        if st == "decentralized":
            blocks = (list(d["C"]),)
        elif st == "rotation":
            blocks = (list(d["C1"]), list(d["C2"]))
        else:
            raise ValueError(f"controller {name}: unknown structure {st!r} (decentralized, rotation, ss, tf)")
        lag = bool(d.get("includes_amplifier_lag", False))
        tau = 0.0
        if lag:
            if any(not b or b[-1]["kind"] != "lag" for b in blocks):
                raise ValueError(f"controller {name}: includes_amplifier_lag needs a final 'lag' factor")
            tau = blocks[0][-1]["tau"]
            blocks = tuple(b[:-1] for b in blocks)
        return cls(
            name=name,
            structure=st,
            blocks=blocks,
            alpha1_deg=float(d.get("alpha1_deg", 0.0)),
            alpha2_deg=float(d.get("alpha2_deg", 0.0)),
            amplifier_lag_tau=tau,
        )

    def plane_io(self) -> tuple[np.ndarray, np.ndarray]:
        """(R_in, R_out): per-plane input and output mixing of the SISO blocks."""
        if self.structure == "decentralized":
            return np.eye(2), np.eye(2)
        return rotation(self.alpha1_deg), rotation(self.alpha2_deg)

    def continuous(self) -> StateSpace:
        """Continuous 4x4 state space y -> C y (without the minus sign and the gain); built once
        per design, its arrays read-only."""
        return self._continuous

    @cached_property
    def _continuous(self) -> StateSpace:
        if self.matrices is not None:
            return self.matrices
        blocks = self.blocks if self.structure == "rotation" else self.blocks * 2
        siso = [siso_state_space(b) for b in blocks]  # per plane: block 1, block 2
        A = block_diag(*[s[0] for s in siso])
        B = block_diag(*[s[1] for s in siso])
        C = block_diag(*[s[2] for s in siso])
        D = block_diag(*[s[3] for s in siso])
        R_in, R_out = self.plane_io()
        # both planes: channels (1x, 2x) then (1y, 2y)
        Rin4 = block_diag(R_in, R_in)
        Rout4 = block_diag(R_out, R_out)
        out = (block_diag(A, A), block_diag(B, B) @ Rin4, Rout4 @ block_diag(C, C), Rout4 @ block_diag(D, D) @ Rin4)
        for m in out:
            m.setflags(write=False)
        return out

    def frequency_response(self, w: np.ndarray) -> np.ndarray:
        """(len(w), 4, 4) complex response of C (positive sign, gain 1)."""
        w = np.asarray(w, float)
        if self.matrices is not None:
            A, B, C, D = self.matrices
            n = A.shape[0]
            return np.array([C @ np.linalg.solve(1j * wk * np.eye(n) - A, B) + D for wk in w]).reshape(w.size, 4, 4)
        R_in, R_out = self.plane_io()
        if self.structure == "rotation":
            g = [frequency_response(b, w) for b in self.blocks]
        else:
            g = [frequency_response(self.blocks[0], w)] * 2
        Cp = np.einsum("im,km,mj->kij", R_out, np.stack(g, axis=1), R_in)  # R_out diag(g1, g2) R_in
        out = np.zeros((w.size, 4, 4), complex)
        out[:, :2, :2] = Cp
        out[:, 2:, 2:] = Cp
        return out

    def to_control(self):
        """The continuous controller as a python-control ``StateSpace`` (y [m] -> C y [A])."""
        import control

        return control.ss(*self.continuous())


def _ss_design(name: str, d: dict) -> StateSpace:
    try:
        A, B, C, D = (np.atleast_2d(np.asarray(d[k], float)) for k in "ABCD")
    except KeyError as e:
        raise ValueError(f"controller {name}: an ss design needs A, B, C, D; missing {e}") from None
    n = A.shape[0] if A.size else 0
    A = A.reshape(n, n)
    B, C = B.reshape(n, 4), C.reshape(4, n)
    if D.shape != (4, 4):
        raise ValueError(f"controller {name}: D must be 4x4 (channels 1x, 2x, 1y, 2y), got {D.shape}")
    return A, B, C, D


def _tf_design(name: str, d: dict) -> StateSpace:
    """The 4x4 realization of ``num``/``den``: SISO (every channel) or 4x4 nested lists."""
    num, den = d.get("num"), d.get("den")
    if num is None or den is None:
        raise ValueError(f"controller {name}: a tf design needs num and den")
    if not isinstance(num[0], list):  # one SISO transfer function per channel
        num, den = (
            [[num if i == j else [0.0] for j in range(4)] for i in range(4)],
            [[den if i == j else [1.0] for j in range(4)] for i in range(4)],
        )
    return realize_tf(num, den)


class PositionController:
    """Discrete controller stepping: i_ref[k] = -gain (Cd x[k] + Dd y[k]); x[k+1] = Ad x[k] + Bd y[k]."""

    def __init__(self, design: ControllerDesign, Ts: float, method: str = "tustin", gain: float = 1.0):
        if Ts <= 0:
            raise ValueError(f"controller sample period must be positive, got {Ts}")
        self.design = design
        self.Ts = Ts
        self.gain = gain
        A, B, C, D = design.continuous()
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), Ts, method=method)
        self.Ad, self.Bd, self.Cd, self.Dd = Ad, Bd, Cd, Dd
        self.x = np.zeros(Ad.shape[0])

    def output(self, y: np.ndarray) -> np.ndarray:
        """i_ref [A] for the present state and measurement y [m]."""
        return -self.gain * (self.Cd @ self.x + self.Dd @ y)

    def update(self, y: np.ndarray) -> None:
        """Advance the state one sample with measurement y [m]."""
        self.x = self.Ad @ self.x + self.Bd @ y

    def set_steady(self, i_ref: np.ndarray) -> None:
        """Put the state where the output is ``i_ref`` [A] at rest with y = 0.

        Needs integral action for a nonzero i_ref. The rest state is solved on the continuous
        realization (A x = 0, C x = -i_ref/gain, rows scaled): both the ZOH and the Tustin
        discretization keep the continuous state and output at rest, and the discrete
        equations (I - Ad) x = 0 are too ill-conditioned at small Ts to solve directly.
        """
        n = self.Ad.shape[0]
        target = -np.asarray(i_ref, float) / (self.gain if self.gain != 0 else 1.0)
        A, _, C, _ = self.design.continuous()
        M = np.vstack([A, C])
        b = np.concatenate([np.zeros(n), target])
        scale = 1.0 / np.maximum(np.linalg.norm(M, axis=1), 1e-300)
        x, *_ = np.linalg.lstsq(M * scale[:, None], b * scale, rcond=None)
        if np.max(np.abs(self.Cd @ x - target)) > 1e-9 * max(1.0, np.max(np.abs(target))) or np.max(
            np.abs(self.Ad @ x - x)
        ) > 1e-9 * max(1.0, np.max(np.abs(x))):
            raise ValueError("the controller cannot hold a nonzero output at rest (no integral action)")
        self.x = x
