"""The assembled rotor FEM, its free-free modes at rest and at speed, and the modal reduction to
the rotor data of :class:`..rotor.RotorModel` (Lantto 1999 Sec 2.3, Eq 8).

One bending plane, two degrees of freedom per node [w, t] (displacement [m], rotation [rad],
t = dw/dz without shear; :mod:`.beam`). The rotor is axisymmetric, so the X-Z plane (w = x,
t = dx/dz) and the Y-Z plane (w = y, t = dy/dz) have the same M and K; spinning at Omega about +z
(from +x towards +y) couples them through the polar inertia G (elements' rho J, disks' polar
inertia on their rotation):

    M q''_X + Omega G q'_Y + K q_X = f_X,     M q''_Y - Omega G q'_X + K q_Y = f_Y,

the form of Eq 8 (for a disk, Id t_x'' + Ip Omega t_y' = M_x with t_y = dx/dz, t_x = -dy/dz).
With r = q_X + j q_Y it is M r'' - j Omega G r' + K r = f, and a whirl r = R e^(j w t) solves
(K - w^2 M + Omega w G) R = 0: w > 0 forward (with the rotation), w < 0 backward. Eq 11's
unsupported critical speeds are the forward synchronous solutions, K R = W^2 (M - G) R.

Modal reduction (free-free, at rest): the two rigid modes are built exactly, a unit
translation (its modal mass the rotor mass) and a unit rotation about the centre of mass,
positive at the 1-end (its modal mass the transverse inertia), as the first two modes of
Lantto's Appendix C; the bending
modes are the lowest eigenvectors of K v = w^2 M v, scaled to a largest nodal displacement of 1,
positive at the 1-end. Modal matrices: M, K (diagonal), G = Phi^T G Phi, D = 2 zeta w M for
the bending modes (material damping, also the rotating damping of Eq 8), B_b, C_S, B_bal the
modes' displacements at the bearing, sensor and unbalance nodes, and the gravity load per mode
Phi^T M 1 (the rotor mass on the translation, zero on the rest by orthogonality).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig, eigh

from .shaft import Shaft

HZ = 2 * np.pi


@dataclass(frozen=True)
class RotorFem:
    """Global matrices of one plane (2 DOF per node: [w_0, t_0, w_1, t_1, ...])."""

    shaft: Shaft
    M: np.ndarray
    K: np.ndarray
    G: np.ndarray

    @classmethod
    def assemble(cls, shaft: Shaft) -> RotorFem:
        n = 2 * len(shaft.nodes)
        M, K, G = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        for k, e in enumerate(shaft.elements):
            s = slice(2 * k, 2 * k + 4)
            M[s, s] += e.mass()
            K[s, s] += e.stiffness()
            G[s, s] += e.gyroscopic()
        for d in shaft.disks:
            i = 2 * d.node
            # centre of mass at w + offset t: (1/2) m (w' + e t')^2 + (1/2) I_t t'^2
            M[i : i + 2, i : i + 2] += d.mass * np.array([[1.0, d.offset], [d.offset, d.offset**2]])
            M[i + 1, i + 1] += d.transverse_inertia
            G[i + 1, i + 1] += d.polar_inertia
        return cls(shaft, M, K, G)

    @property
    def dofs(self) -> int:
        return self.M.shape[0]

    def displacement_row(self, node: int) -> np.ndarray:
        """Selects the displacement w of ``node`` from a DOF vector."""
        r = np.zeros(self.dofs)
        r[2 * node] = 1.0
        return r

    # ---- modes ------------------------------------------------------------------------------
    def rigid_modes(self) -> np.ndarray:
        """(dofs, 2): unit translation; unit rotation about the centre of mass, positive at the 1-end
        (w = z_c - z, t = -1)."""
        z = self.shaft.nodes
        zc = self.shaft.centre_of_mass()
        T = np.zeros((self.dofs, 2))
        T[0::2, 0] = 1.0
        T[0::2, 1] = zc - z  # positive at the 1-end, as the bending modes
        T[1::2, 1] = -1.0
        return T

    def bending_modes(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """(frequencies [Hz], shapes (dofs, count)) of the lowest free-free bending modes at rest."""
        if count > self.dofs - 2:
            raise ValueError(f"{count} bending modes asked for, the FEM has {self.dofs - 2} (use more elements)")
        w2, V = eigh(self.K, self.M, subset_by_index=[2, 1 + count])
        return np.sqrt(np.maximum(w2, 0.0)) / HZ, _scaled(V)

    def modal_basis(self, count: int) -> np.ndarray:
        """(dofs, 2 + count): the rigid modes and the lowest ``count`` bending modes at rest."""
        return np.hstack([self.rigid_modes(), self.bending_modes(count)[1]])

    def whirl(self, omega: float) -> np.ndarray:
        """Whirl frequencies [Hz] of the free-free rotor at speed ``omega`` [rad/s], sorted by
        |w|: forward > 0, backward < 0 (the rigid modes' zeros and, at speed, the rigid
        conical nutation Omega Ip / It among them)."""
        w = whirl_modes(self.M, self.K, self.G, omega)[0]
        return w[np.argsort(np.abs(w))]

    def critical_speeds(self, count: int, backward: bool = False) -> np.ndarray:
        """The lowest unsupported (free-free) critical speeds [Hz]: forward K R = W^2 (M - G) R
        (Eq 11), or with ``backward`` the speeds where a backward whirl is synchronous,
        K R = W^2 (M + G) R."""
        w2 = eig(self.K, self.M + self.G if backward else self.M - self.G, right=False)
        w2 = w2.real[(np.abs(w2.imag) < 1e-9 * np.abs(w2.real) + 1e-12) & (w2.real > 1e-6 * np.max(np.abs(w2.real)))]
        return np.sort(np.sqrt(w2))[:count] / HZ

    def receptance(self, f: np.ndarray, force_node: int, response_node: int) -> np.ndarray:
        """Displacement at ``response_node`` per force at ``force_node`` [m/N], at rest,
        undamped, at the frequencies ``f`` [Hz] (> 0: the free rotor has no static answer)."""
        b, c = self.displacement_row(force_node), self.displacement_row(response_node)
        return np.array([c @ np.linalg.solve(self.K - (HZ * fi) ** 2 * self.M, b) for fi in np.asarray(f, float)])

    # ---- reduction ----------------------------------------------------------------------------
    def residual_modes(self, bending: int) -> np.ndarray:
        """(dofs, 2): the static response to a unit force at each bearing of the bending modes
        above the lowest ``bending`` (inertia-relieved residual flexibility), made M- and
        K-orthogonal (Ritz vectors of their span), scaled as the bending modes."""
        w2, V = eigh(self.K, self.M)
        V = V / np.sqrt(np.einsum("ij,jk,ki->i", V.T, self.M, V))[None, :]  # mass-normalized
        drop = V[:, 2 + bending :] / w2[2 + bending :][None, :]
        B = np.array([self.displacement_row(s.node) for s in self.shaft.stations_of("bearing")]).T
        X = drop @ (V[:, 2 + bending :].T @ B)
        _, Y = eigh(X.T @ self.K @ X, X.T @ self.M @ X)
        return _scaled(X @ Y)

    def reduce(self, bending: int, residual: bool = False) -> ModalRotor:
        """The modal model with the two rigid modes and the lowest ``bending`` bending modes, and
        with ``residual`` two more: :meth:`residual_modes` (modal truncation augmentation: the
        bearing-force response of the truncated modes, exact at zero frequency and nearly so below
        the retained band)."""
        f_b, Vb = self.bending_modes(bending)
        extra = []
        if residual:
            Vr = self.residual_modes(bending)
            f_r = np.sqrt(np.diag(Vr.T @ self.K @ Vr) / np.diag(Vr.T @ self.M @ Vr)) / HZ
            f_b, Vb = np.concatenate([f_b, f_r]), np.hstack([Vb, Vr])
            extra = ["residual 1", "residual 2"]
        Phi = np.hstack([self.rigid_modes(), Vb])
        Mm = Phi.T @ self.M @ Phi
        Km = Phi.T @ self.K @ Phi
        Gm = Phi.T @ self.G @ Phi
        sh = self.shaft
        zeta = sh.damping_ratio
        m_diag = np.diag(Mm).copy()
        k_diag = np.concatenate([[0.0, 0.0], (HZ * f_b) ** 2 * m_diag[2:]])
        D = np.concatenate([[0.0, 0.0], 2 * zeta * HZ * f_b * m_diag[2:]])
        rows = lambda kind: np.array([Phi[2 * s.node] for s in sh.stations_of(kind)])
        bal = sh.stations_of("unbalance")
        return ModalRotor(
            names=["translation", "conical"] + [f"bending {k + 1}" for k in range(bending)] + extra,
            M=m_diag,
            K=k_diag,
            D=D,
            G=_rounding_to_zero(0.5 * (Gm + Gm.T)),
            B_b=rows("bearing").T,
            C_S=rows("sensor"),
            B_bal=rows("unbalance").T if bal else np.zeros((Phi.shape[1], 0)),
            gravity_modal_mass=_rounding_to_zero(Phi.T @ self.M @ self.rigid_modes()[:, 0]),
            off_diagonal=float(
                max(
                    np.max(np.abs(Mm - np.diag(m_diag))) / np.max(m_diag),
                    np.max(np.abs(Km - np.diag(np.diag(Km)))) / max(np.max(np.abs(Km)), 1e-300),
                )
            ),
            bearings=[s.name for s in sh.stations_of("bearing")],
            sensors=[s.name for s in sh.stations_of("sensor")],
            planes=[s.name for s in bal],
            shapes=Phi,
        )


def whirl_modes(
    M: np.ndarray, K: np.ndarray, G: np.ndarray, omega: float, vectors: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """(whirl frequencies [Hz], their displacement vectors or None) of M r'' - j Omega G r' + K r = 0
    at ``omega`` [rad/s] (the module docstring): r = R e^(j w t), w > 0 forward, w < 0 backward."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), 1j * omega * np.linalg.solve(M, G)]])
    if vectors:
        s, V = eig(A)
        return (s / 1j).real / HZ, V[:n]
    return (eig(A, right=False) / 1j).real / HZ, None  # s = j w, undamped: w real


def _scaled(V: np.ndarray) -> np.ndarray:
    """Mode shapes (dofs, k) scaled to a largest nodal displacement of 1, positive at the first
    node that moves (the 1-end)."""
    w = V[0::2]
    first = w[np.argmax(np.abs(w) > 1e-9 * np.max(np.abs(w), axis=0), axis=0), np.arange(V.shape[1])]
    return V * (np.sign(first) / np.max(np.abs(w), axis=0))[None, :]


def _rounding_to_zero(a: np.ndarray, rel: float = 1e-10) -> np.ndarray:
    """``a`` with the entries below ``rel`` of its largest set to 0: terms that vanish exactly by
    orthogonality (the translation's gyroscopic row, the bending modes' gravity load) and are left
    as rounding by the projection."""
    a = np.array(a, float)
    a[np.abs(a) < rel * np.max(np.abs(a))] = 0.0
    return a


@dataclass(frozen=True)
class ModalRotor:
    """The reduced model: the arrays of a rotor.toml (:class:`..rotor.RotorModel`), the mode names,
    the station names, the mode shapes (dofs, modes) and the largest relative off-diagonal term
    of the projected M and K (zero up to rounding: the modes are M- and K-orthogonal)."""

    names: list[str]
    M: np.ndarray
    K: np.ndarray
    D: np.ndarray
    G: np.ndarray
    B_b: np.ndarray
    C_S: np.ndarray
    B_bal: np.ndarray
    gravity_modal_mass: np.ndarray
    off_diagonal: float
    bearings: list[str]
    sensors: list[str]
    planes: list[str]
    shapes: np.ndarray

    def rotor_data(self) -> dict:
        """The dict :meth:`..rotor.RotorModel.from_dict` reads."""
        return {
            "modes": self.names,
            "stations_bearing": self.bearings,
            "stations_sensor": self.sensors,
            "planes_balancing": self.planes,
            "M": self.M.tolist(),
            "K": self.K.tolist(),
            "D": self.D.tolist(),
            "G": self.G.tolist(),
            "B_b": self.B_b.tolist(),
            "B_bal": self.B_bal.tolist(),
            "C_S": self.C_S.tolist(),
            "gravity_modal_mass": self.gravity_modal_mass.tolist(),
        }
