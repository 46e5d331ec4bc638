"""A rigid rotor on two radial AMBs with voltage-driven coils: the 12-state model of Kim, Jung and
Yang (2000), Eq 1-18 (the MBC500 test rig of Magnetic Moments).

Coordinates (Eq 9): the stator frame has z vertical, pointing *down* (gravity M g is +z), y
horizontal; the rotor centre is at (y_s, z_s), tilted by theta (vertical plane) and psi (horizontal
plane); the two bearings are at -l (left, "l") and +l (right, "r") along the shaft. Each bearing
has two opposed magnet pairs: 1 (above) / 2 (below) vertically, 3 / 4 horizontally; the pair
currents move in opposition (Eq 14), so each axis has one coil-voltage input.

State x = [g_w, dg_w/dt, i] (Eq 18), 12 entries:

* g_w = [g_l1, g_r1, g_l3, g_r3] - W: air-gap deviations at the magnets 1 and 3 of each bearing [m]
  (g_l1 = W + z_s - l theta, ..., Eq 9), which is also the measured output y;
* their rates [m/s];
* i = [i_l1, i_r1, i_l3, i_r3]: coil-current deviations [A] (i_l2 = -i_l1, ...).

Input u = [e_l1, e_r1, e_l3, e_r3]: coil-voltage deviations [V], e = L di/dt + R i (Eq 10, the
motion voltage neglected as in the paper). Force law f = k (i/g)^2 linearized at the bias point
(Eq 11-13): each magnet's bias force F and current I are data. Gyroscopics at the spin speed
omega [rad/s] couple theta and psi through J_x/J_y (Eq 15, with the entry printed omega_y J_x/J_y
read as omega_x J_x/J_y). ``alpha`` is the motor's unbalanced-attraction coefficient of Eq 7 [N/m]
(A_1 = alpha/W on y_s, z_s; the paper gives no value).

The integral-type servo (Eq 19-20) appends v' = r - y: the 16-state system a state feedback
u = F x + G v (Eq 21, 25) is designed for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAGNETS = ("l1", "l2", "l3", "l4", "r1", "r2", "r3", "r4")
AXES = ("l1", "r1", "l3", "r3")  # the coil-voltage inputs and gap outputs, in this order
PARTNER = {"l1": "l2", "r1": "r2", "l3": "l4", "r3": "r4"}  # the opposed magnet of each axis


@dataclass(frozen=True)
class VoltageAmbModel:
    W: float  # [m] nominal air gap
    R: float  # [Ohm] coil resistance
    L: float  # [H] coil inductance
    k: float  # [N m^2/A^2] force constant, f = k (i/g)^2
    J_x: float  # [kg m^2] polar moment of inertia
    J_y: float  # [kg m^2] transverse moment of inertia
    l: float  # [m] bearing lever arm from the centre (the paper's "length l")
    M: float  # [kg] rotor mass
    F: dict  # magnet -> bias force [N]
    I: dict  # magnet -> bias current [A]
    alpha: float = 0.0  # [N/m] unbalanced magnetic attraction of the motor (Eq 7)

    @classmethod
    def from_dict(cls, d: dict) -> VoltageAmbModel:
        b = d["bias"]
        return cls(
            W=d["W"],
            R=d["R"],
            L=d["L"],
            k=d["k"],
            J_x=d["J_x"],
            J_y=d["J_y"],
            l=d["l"],
            M=d["M"],
            F={m: b["force"][m] for m in MAGNETS},
            I={m: b["current"][m] for m in MAGNETS},
            alpha=d.get("alpha", 0.0),
        )

    def bias_force_from_law(self) -> dict:
        """k (I/W)^2 per magnet [N]: the force law at the bias point (compare with ``F``)."""
        return {m: self.k * (self.I[m] / self.W) ** 2 for m in MAGNETS}

    def levitation_force(self) -> float:
        """Net upward bias force of both bearings [N] (magnets 1 above, 2 below); M g at equilibrium."""
        return sum(self.F[f"{s}1"] - self.F[f"{s}2"] for s in "lr")

    def state_space(self, omega: float = 0.0, R: float | None = None, M: float | None = None):
        """(A_p, B_p, C_p) of Eq 18 at spin speed ``omega`` [rad/s]; ``R`` [Ohm] and ``M`` [kg]
        override the nominal values (the polytope of Table 2; the bias point is kept)."""
        R = self.R if R is None else R
        M = self.M if M is None else M
        W, l, F, I, Jy = self.W, self.l, self.F, self.I, self.J_y
        A1 = np.diag([self.alpha / W, self.alpha / W, 0.0, 0.0])
        B1 = np.array([[0, 0, 1 / M, 1 / M], [-1 / M, -1 / M, 0, 0], [l / Jy, -l / Jy, 0, 0], [0, 0, l / Jy, -l / Jy]])
        s = {a: F[a] + F[PARTNER[a]] for a in AXES}  # pair sums F_1 + F_2, F_3 + F_4
        C2 = (
            2
            / W
            * np.array(
                [
                    [0, -s["l1"], l * s["l1"], 0],
                    [0, -s["r1"], -l * s["r1"], 0],
                    [s["l3"], 0, 0, l * s["l3"]],
                    [s["r3"], 0, 0, -l * s["r3"]],
                ]
            )
        )
        C3 = 2 * np.diag([F[a] / I[a] + F[PARTNER[a]] / I[PARTNER[a]] for a in AXES])
        g = omega * self.J_x / Jy
        A2 = np.array([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, -g], [0, 0, g, 0]], float)
        C1 = np.array([[0, 1, -l, 0], [0, 1, l, 0], [-1, 0, 0, -l], [-1, 0, 0, l]])
        C1i = np.linalg.inv(C1)
        Z, E = np.zeros((4, 4)), np.eye(4)
        A = np.block([[Z, E, Z], [C1 @ (A1 + B1 @ C2) @ C1i, C1 @ A2 @ C1i, C1 @ B1 @ C3], [Z, Z, -R / self.L * E]])
        B = np.vstack([Z, Z, E / self.L])
        C = np.hstack([E, Z, Z])
        return A, B, C

    def servo(self, omega: float = 0.0, R: float | None = None, M: float | None = None):
        """(A, B) of the integral-type servo (Eq 20): states [x (12), v (4)], v' = r - y (r = 0)."""
        A, B, C = self.state_space(omega, R, M)
        Aa = np.zeros((16, 16))
        Aa[:12, :12] = A
        Aa[12:, :12] = -C
        return Aa, np.vstack([B, np.zeros((4, 4))])


def polytope(model: VoltageAmbModel, uncertainty: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 2^3 servo vertices (Eq 29-30) over ``uncertainty`` = {"speed_rpm": [lo, hi], "R": [..],
    "M": [..]} (Table 2): (A, B) of :meth:`VoltageAmbModel.servo` at every corner."""
    return [
        model.servo(rpm * 2 * np.pi / 60, R, M)
        for rpm in uncertainty["speed_rpm"]
        for R in uncertainty["R"]
        for M in uncertainty["M"]
    ]


def robust_servo_design(model: VoltageAmbModel, uncertainty: dict, settings: dict, u_max: float):
    """H-infinity state feedback K = [F G] (u = F x + G v) for the integral servo over the polytope
    (Eq 27, 31-32): w the output disturbance (B_w = [0; -I], the error e = -(C x + w)), decay rate
    ``settings["alpha"]`` [1/s], coil voltages within ``u_max`` [V] for a levitation with both
    vertical gaps ``settings["initial_gap"]`` [m] off centre. Returns a :class:`LmiDesign`."""
    from .controllers.lmi import hinf_state_feedback

    Bw = np.vstack([np.zeros((12, 4)), -np.eye(4)])
    Cz = -np.hstack([np.eye(4), np.zeros((4, 12))])
    x0 = np.zeros(16)
    x0[:2] = settings["initial_gap"]
    gap, rate, current, integral = settings["state_scale"]
    scale = [gap] * 4 + [rate] * 4 + [current] * 4 + [integral] * 4
    return hinf_state_feedback(
        polytope(model, uncertainty),
        Bw,
        Cz,
        -np.eye(4),
        alpha=settings["alpha"],
        u_max=u_max,
        initial_states=[x0],
        state_scale=scale,
        input_scale=settings["input_scale"],
        time_scale=settings["time_scale"],
        w_scale=settings["w_scale"],
    )


class VoltageAmbPlant:
    """The model of :class:`VoltageAmbModel` stepped in time: exact zero-order-hold steps of the
    linear model (matrix exponential, cached per step size and operating point), the coil
    voltages clipped to +/- ``V_max`` [V] first (the amplifier's limit), the measured gaps
    ``y = g_w + d`` with an output disturbance ``d`` [m] (Fig 2's w)."""

    def __init__(
        self, model: VoltageAmbModel, V_max: float, omega: float = 0.0, R: float | None = None, M: float | None = None
    ):
        for name, v in (("V_max", V_max), ("R", model.R if R is None else R), ("M", model.M if M is None else M)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v}")
        self.model, self.V_max = model, V_max
        self.A, self.B, _ = model.state_space(omega, R, M)
        self.x = np.zeros(12)
        self.saturated = np.zeros(4, bool)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def set_gaps(self, g0: np.ndarray) -> None:
        """Start at rest with gap deviations ``g0`` [m] (rates and current deviations zero)."""
        self.x = np.concatenate([np.asarray(g0, float), np.zeros(8)])

    def _zoh(self, h: float):
        if h not in self._cache:
            from scipy.signal import cont2discrete

            Ad, Bd, *_ = cont2discrete((self.A, self.B, np.eye(12), np.zeros((12, 4))), h, method="zoh")
            self._cache[h] = Ad, Bd
        return self._cache[h]

    def step(self, h: float, u: np.ndarray) -> None:
        """Advance ``h`` [s] with coil-voltage deviations ``u`` [V] held (clipped to V_max)."""
        u = np.asarray(u, float)
        self.saturated = np.abs(u) > self.V_max
        Ad, Bd = self._zoh(h)
        self.x = Ad @ self.x + Bd @ np.clip(u, -self.V_max, self.V_max)

    def outputs(self, d: np.ndarray) -> dict[str, np.ndarray]:
        """Measured gaps y = g + d [m], true gaps g [m], their rates [m/s], coil currents [A]."""
        g = self.x[:4]
        return {"y": g + np.asarray(d, float), "g": g, "gdot": self.x[4:8], "i": self.x[8:]}
