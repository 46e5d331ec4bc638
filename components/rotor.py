"""Two-plane modal rotor model of Lantto (1999) Eq 8, without bearing stiffness.

Generalized coordinates per plane q_X, q_Y (n modes each). Equations of motion (Eq 8 with
the -c0 B_b B_b^T term removed: the position stiffness belongs to the actuator here):

    M q''_X + D q'_X + K q_X + Omega G q'_Y + Omega D q_Y = B_b (F_X + Fd_X) + g_X m_g + Omega^2 (cos(beta) U_X - sin(beta) U_Y)
    M q''_Y + D q'_Y + K q_Y - Omega G q'_X - Omega D q_X = B_b (F_Y + Fd_Y) + g_Y m_g + Omega^2 (sin(beta) U_X + cos(beta) U_Y)

Omega [rad/s] is the speed, beta [rad] the rotation angle (d beta/dt = Omega), U_X + j U_Y =
B_bal u_C with u_C the complex balancing-plane unbalances [kg m], m_g the generalized gravity
mass per mode [kg] and (g_X, g_Y) the gravity vector [m/s^2]. Outputs: sensor displacements
y = C_S q [m], magnet-location displacements p = B_b^T q [m] and velocities v = B_b^T q' [m/s].
Bearing forces F [N] are positive along +x/+y. Vector order everywhere: 1x, 2x, 1y, 2y.

The linear part is discretized exactly (zero-order hold of the forces over a step, matrix
exponential); the unbalance excitation is integrated exactly too, by augmenting the state with
(cos beta, sin beta), which rotate at Omega. A change of Omega re-discretizes (cached).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from .retainer import RetainerBearings


@dataclass(frozen=True)
class RotorModel:
    """Modal matrices of a free-free rotor (one plane; both planes are equal)."""

    M: np.ndarray  # (n,)  modal masses
    K: np.ndarray  # (n,)  modal stiffnesses
    D: np.ndarray  # (n,)  modal damping, also the rotating damping of Eq 8
    G: np.ndarray  # (n,n) gyroscopic matrix
    B_b: np.ndarray  # (n,2) bearing forces -> generalized forces
    B_bal: np.ndarray  # (n,m) balancing-plane forces -> generalized forces
    C_S: np.ndarray  # (2,n) generalized coordinates -> sensor displacements
    gravity_modal_mass: np.ndarray  # (n,) generalized gravity load per unit acceleration [kg]
    name: str = ""

    @classmethod
    def from_dict(cls, d: dict) -> RotorModel:
        """Build from the dict of a ``models/<machine>/rotor.toml`` file, checking shapes."""
        arr = {}
        for k in ("M", "K", "D", "G", "B_b", "B_bal", "C_S", "gravity_modal_mass"):
            if k not in d:
                raise ValueError(f"rotor data: missing {k}")
            try:
                arr[k] = np.asarray(d[k], float)
            except ValueError:
                raise ValueError(f"rotor data: {k} is not a rectangular array of numbers") from None
        M = arr.pop("M")
        n = M.size
        shapes = {"K": (n,), "D": (n,), "G": (n, n), "B_b": (n, 2), "C_S": (2, n), "gravity_modal_mass": (n,)}
        for k, s in shapes.items():
            if arr[k].shape != s:
                raise ValueError(f"rotor data: {k} has shape {arr[k].shape}, expected {s}")
        if arr["B_bal"].ndim != 2 or arr["B_bal"].shape[0] != n:
            raise ValueError(f"rotor data: B_bal has shape {arr['B_bal'].shape}, expected ({n}, planes)")
        if np.any(M <= 0):
            raise ValueError("rotor data: modal masses must be positive")
        return cls(M=M, name=str(d.get("name", "")), **arr)

    @property
    def n(self) -> int:
        return self.M.size

    def state_space(self, omega: float) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time (A, B) at speed ``omega`` [rad/s].

        State x = [q_X, q_Y, q'_X, q'_Y] (4n); input u = [F_1x, F_2x, F_1y, F_2y] [N] in
        generalized form through B_b. Used by analysis; the stepping uses :class:`Rotor`.
        """
        n = self.n
        Minv = np.diag(1.0 / self.M)
        K, D, G = np.diag(self.K), np.diag(self.D), self.G
        Z = np.zeros((n, n))
        # second-order blocks [X; Y]
        Kt = np.block([[K, omega * D], [-omega * D, K]])
        Dt = np.block([[D, omega * G], [-omega * G, D]])
        Mi = np.block([[Minv, Z], [Z, Minv]])
        A = np.block([[np.zeros((2 * n, 2 * n)), np.eye(2 * n)], [-Mi @ Kt, -Mi @ Dt]])
        Bf = np.zeros((2 * n, 4))
        Bf[:n, 0:2] = self.B_b
        Bf[n:, 2:4] = self.B_b
        B = np.vstack([np.zeros((2 * n, 4)), Mi @ Bf])
        return A, B

    def output_matrices(self) -> dict[str, np.ndarray]:
        """Output maps from the state [q_X, q_Y, q'_X, q'_Y]: ``y`` (C_S), ``p`` and ``v`` (B_b^T)."""
        n = self.n
        Cy = np.zeros((4, 4 * n))
        Cp = np.zeros((4, 4 * n))
        Cv = np.zeros((4, 4 * n))
        Cy[0:2, 0:n] = self.C_S
        Cy[2:4, n : 2 * n] = self.C_S
        Cp[0:2, 0:n] = self.B_b.T
        Cp[2:4, n : 2 * n] = self.B_b.T
        Cv[0:2, 2 * n : 3 * n] = self.B_b.T
        Cv[2:4, 3 * n : 4 * n] = self.B_b.T
        return {"y": Cy, "p": Cp, "v": Cv}

    def free_free_frequencies(self, omega: float = 0.0) -> np.ndarray:
        """Sorted positive eigenfrequencies [Hz] of the free (unsupported) rotor at speed omega."""
        A, _ = self.state_space(omega)
        lam = np.linalg.eigvals(A)
        f = np.abs(lam.imag[lam.imag > 1e-6]) / (2 * np.pi)
        return np.sort(f)

    def unsupported_critical_speeds(self) -> np.ndarray:
        """Positive solutions of Eq 11, K v = W^2 (M - G) v, as speeds [Hz] (bending modes only).

        The rigid-body modes give the two zero solutions; negative ones (forward whirl that the
        speed never reaches) are dropped.
        """
        A = np.diag(self.M) - self.G
        flex = self.K > 0
        w2 = np.linalg.eigvals(np.linalg.solve(A[np.ix_(flex, flex)], np.diag(self.K[flex])))
        w2 = w2.real[(w2.real > 0) & (np.abs(w2.imag) < 1e-9 * np.abs(w2.real))]
        return np.sort(np.sqrt(w2)) / (2 * np.pi)

    def static_deflection(self, gravity: tuple[float, float], omega: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Levitated static state with zero sensor readings.

        Solves K q + circulatory(omega) q = B_b F + m_g g and C_S q = 0 for the modal
        coordinates q = [q_X, q_Y] and the bearing forces F = [F_1x, F_2x, F_1y, F_2y] that
        hold the rotor still with the sensors at zero (what integral control settles to).
        """
        n = self.n
        Kt = np.block([[np.diag(self.K), omega * np.diag(self.D)], [-omega * np.diag(self.D), np.diag(self.K)]])
        Bf = np.zeros((2 * n, 4))
        Bf[:n, 0:2] = self.B_b
        Bf[n:, 2:4] = self.B_b
        Cs = np.zeros((4, 2 * n))
        Cs[0:2, :n] = self.C_S
        Cs[2:4, n:] = self.C_S
        fg = np.concatenate([self.gravity_modal_mass * gravity[0], self.gravity_modal_mass * gravity[1]])
        A = np.block([[Kt, -Bf], [Cs, np.zeros((4, 4))]])
        b = np.concatenate([fg, np.zeros(4)])
        # LU where the system is regular (exact zeros stay zeros: no gravity along x, no x motion);
        # least squares for a rotor whose sensors do not see every rigid mode
        if np.linalg.matrix_rank(A) == A.shape[0]:
            sol = np.linalg.solve(A, b)
        else:
            sol = np.linalg.lstsq(A, b, rcond=None)[0]
        return sol[: 2 * n], sol[2 * n :]


@dataclass
class Rotor:
    """Stepping rotor: state, exact discretization, outputs. SI units, order 1x, 2x, 1y, 2y."""

    model: RotorModel
    gravity: tuple[float, float] = (0.0, -9.81)  # [m/s^2] along (x, y)
    unbalance: np.ndarray | None = None  # (m,) complex [kg m] per balancing plane
    omega: float = 0.0  # [rad/s]
    beta: float = 0.0  # [rad]
    x: np.ndarray = field(default=None)  # [q_X, q_Y, q'_X, q'_Y]
    retainer: RetainerBearings | None = None  # touchdown bearings at the magnet locations
    omega_resolution: float = 0.0  # [rad/s] speed grid of the discretization (0 = exact)
    sensor_gain: tuple = (1.0, 1.0, 1.0, 1.0)  # [-] sensitivity factor per sensor (Lantto's K_out)
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        n = self.model.n
        if self.x is None:
            self.x = np.zeros(4 * n)
        if self.unbalance is None:
            self.unbalance = np.zeros(self.model.B_bal.shape[1], complex)
        self._C = self.model.output_matrices()
        self._Cout = np.vstack([self._C["y"], self._C["p"], self._C["v"]])

    # ---- discretization -------------------------------------------------------------
    def _discretize(self, omega: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact ZOH discretization of the state augmented with (cos beta, sin beta).

        Returns (Phi, Gam): x_aug(k+1) = Phi x_aug(k) + Gam u(k), x_aug = [x, cos b, sin b],
        u = [F(4) + Fd(4) summed per channel, 1 (gravity)].
        """
        m = self.model
        n = m.n
        A, B = m.state_space(omega)
        N = 4 * n
        Aa = np.zeros((N + 2, N + 2))
        Aa[:N, :N] = A
        # unbalance forcing Omega^2 (cos b U_X - sin b U_Y), Omega^2 (sin b U_X + cos b U_Y)
        U = m.B_bal @ self.unbalance
        UX, UY = U.real, U.imag
        Minv = 1.0 / m.M
        w2 = omega * omega
        Aa[2 * n : 3 * n, N] = w2 * Minv * UX
        Aa[2 * n : 3 * n, N + 1] = -w2 * Minv * UY
        Aa[3 * n : 4 * n, N] = w2 * Minv * UY
        Aa[3 * n : 4 * n, N + 1] = w2 * Minv * UX
        Aa[N, N + 1] = -omega
        Aa[N + 1, N] = omega
        Ba = np.zeros((N + 2, 5))
        Ba[:N, :4] = B
        Ba[2 * n : 3 * n, 4] = Minv * m.gravity_modal_mass * self.gravity[0]
        Ba[3 * n : 4 * n, 4] = Minv * m.gravity_modal_mass * self.gravity[1]
        Z = np.zeros((N + 7, N + 7))
        Z[: N + 2, : N + 2] = Aa * h
        Z[: N + 2, N + 2 :] = Ba * h
        E = expm(Z)
        return E[: N + 2, : N + 2].copy(), E[: N + 2, N + 2 :].copy()

    def _matrices(self, h: float):
        """Discretization at the current speed; on a speed grid of ``omega_resolution`` if set.

        During a speed ramp every step has a new speed; a grid of e.g. 0.5 rad/s (0.08 Hz) lets one
        matrix exponential serve many steps. The rotation angle beta always integrates the exact
        speed, and (cos beta, sin beta) are re-set from it every step.
        """
        om = self.omega
        if self.omega_resolution > 0.0:
            om = round(om / self.omega_resolution) * self.omega_resolution
        key = (om, h)
        mats = self._cache.get(key)
        if mats is None:
            if len(self._cache) > 64:
                self._cache.clear()
            mats = self._discretize(om, h)
            self._cache[key] = mats
        return mats

    # ---- stepping -------------------------------------------------------------------
    def step(self, h: float, F: np.ndarray, Fd: np.ndarray | None = None) -> None:
        """Advance by ``h`` [s] with bearing forces ``F`` and disturbance forces ``Fd`` [N] held.

        A simulated retainer contact force (evaluated at the start of the step) is held too.
        """
        Phi, Gam = self._matrices(h)
        u = np.empty(5)
        u[:4] = F
        if Fd is not None:
            u[:4] += Fd
        if self.retainer is not None and self.retainer.stiffness > 0.0:
            u[:4] += self.contact()[0]
        u[4] = 1.0
        N = self.x.size
        xa = np.empty(N + 2)
        xa[:N] = self.x
        xa[N] = np.cos(self.beta)
        xa[N + 1] = np.sin(self.beta)
        self.x = (Phi @ xa + Gam @ u)[:N]
        self.beta += self.omega * h

    def outputs(self) -> np.ndarray:
        """[y(4), p(4), v(4)] at the current state: sensors [m] (times ``sensor_gain``), magnets [m],
        magnet velocities [m/s]."""
        out = self._Cout @ self.x
        if self.sensor_gain != (1.0, 1.0, 1.0, 1.0):
            out[:4] *= self.sensor_gain
        return out

    def contact(self) -> tuple[list[float], list[float]]:
        """(retainer contact force per channel [N], contact flag per end) at the current state."""
        if self.retainer is None:
            return [0.0] * 4, [0.0, 0.0]
        out = self.outputs()
        return self.retainer.contact(out[4:8], out[8:12], self.omega)

    def set_levitated(self) -> np.ndarray:
        """Put the rotor at rest at its levitated static equilibrium (sensors at zero).

        Returns the bearing forces [N] (order 1x, 2x, 1y, 2y) that hold it there.
        """
        q, F = self.model.static_deflection(self.gravity, self.omega)
        n = self.model.n
        self.x = np.concatenate([q, np.zeros(2 * n)])
        return F
