"""The linear AMB loop (Lantto 1999 Fig 20 / Eq 22) assembled from the components.

Blocks, channel order 1x, 2x, 1y, 2y everywhere:

* plant R(s): controlled bearing forces F_cur [N] -> sensor displacements y [m]; the rotor of
  :class:`RotorModel` with the position stiffness ``-c0 B_b B_b^T`` of the linear actuator inside
  (Eq 22);
* actuator G_b(s) = h_f0 k_cf / (L_dyn0 s + k_cf) per channel (Eq 3), control-current reference
  [A] -> controlled force [N], times 1 / (tau s + 1) where the actuator has an eddy-current lag
  (``ActuatorParams.lag_tau``), followed by the actuator's own static input gain K_act
  (``ActuatorParams.input_gain``: force factors and x-y coupling), as the linear actuator FMU;
* controller C(s) of :class:`ControllerDesign` (y [m] -> i_ref [A], used with a minus sign).

With an :class:`OperatingPoint` the actuator is linearized per channel at a static operating
point (the levitated rest of the nonlinear actuator: a loaded axis has its own current and position
stiffness) instead of the nominal h_f0, c0, k_cf / L_dyn0 of every channel; its motion voltage
(the back EMF of the moving rotor in each coil, which Eq 22 neglects) enters the plant as a force
-g s / (s + k_c) p per coil on the displacement p at the magnet, one state per coil.

Uncertain gains (Fig 20): ``K_in`` (4x4) multiplies the force at the plant input, ``K_out``
(4x4) the measured displacement, on top of what the loop's actuator (K_act, the lag) and sensors
(``sensor_gain``, the rotor FMU's parameters) already carry. The open loop cut at the plant input is
``L_in = K_in K_act G_b C K_out R``; cut at the plant output (sensor)
``L_out = K_out R K_in K_act G_b C``. Closed loop: y = R (F_d + K_in K_act F_cur), F_cur = -G_b C K_out y,
R including the sensor gains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..actuator import ActuatorParams
from ..controllers.position import ControllerDesign
from ..rotor import RotorModel


@dataclass(frozen=True)
class OperatingPoint:
    """The actuator linearized per channel (1x, 2x, 1y, 2y) at a static operating point:
    current stiffness ``h_f`` [N/A], position stiffness ``c`` [N/m] (a positive c destabilizes,
    as c0), the current loop's bandwidth ``k`` [1/s] (k_cf / L_dyn0 for the nominal actuator),
    and ``motion``: per channel the (g [N/m], k_c [1/s]) of each coil's motion voltage (see
    :meth:`Actuator.channel_linearization`; empty: none)."""

    h_f: tuple[float, float, float, float]
    c: tuple[float, float, float, float]
    k: tuple[float, float, float, float]
    motion: tuple = ()


@dataclass(frozen=True)
class LinearLoop:
    rotor: RotorModel
    actuator: ActuatorParams
    controller: ControllerDesign
    sensor_gain: tuple = (1.0, 1.0, 1.0, 1.0)  # [-] sensitivity factor per sensor (rotor FMU's sensor_gain_*)
    operating_point: OperatingPoint | None = None  # None: the nominal h_f0, c0, k_cf / L in every channel

    def h_f(self) -> np.ndarray:
        """Current stiffness per channel [N/A]."""
        op = self.operating_point
        return np.asarray(op.h_f, float) if op else np.full(4, self.actuator.h_f0)

    def c(self) -> np.ndarray:
        """Position stiffness per channel [N/m]."""
        op = self.operating_point
        return np.asarray(op.c, float) if op else np.full(4, self.actuator.c0)

    def k(self) -> np.ndarray:
        """Current-loop bandwidth per channel [1/s]."""
        op = self.operating_point
        return np.asarray(op.k, float) if op else np.full(4, self.actuator.k_cf / self.actuator.L)

    # ---- state-space blocks -------------------------------------------------------------
    _plants: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def plant(self, omega: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of R(s) at speed ``omega`` [rad/s], position stiffness included (kept per
        speed, read-only: the stability maps ask for the same speed thousands of times)."""
        kept = self._plants.get(omega)
        if kept is None:
            A, B = self.rotor.state_space(omega)
            out = self.rotor.output_matrices()
            A = A + B @ (self.c()[:, None] * out["p"])
            C = np.asarray(self.sensor_gain, float)[:, None] * out["y"]
            op = self.operating_point
            if op is not None and op.motion:
                # one state w per coil: w' = -k_c w + g v (v: velocity at the magnet), force -w
                g, kc = np.asarray(op.motion, float).reshape(8, 2).T  # coils 1x up, 1x down, 2x up, ...
                to_channel = np.repeat(np.eye(4), 2, axis=0)  # (8, 4)
                A = np.block([[A, -B @ to_channel.T], [g[:, None] * (to_channel @ out["v"]), -np.diag(kc)]])
                B = np.vstack([B, np.zeros((8, 4))])
                C = np.hstack([C, np.zeros((4, 8))])
            kept = (A, B, C)
            for m in kept:
                m.setflags(write=False)
            if len(self._plants) < 64:
                self._plants[omega] = kept
        return kept

    def closed_loop_matrix(
        self, omega: float, gain: float = 1.0, K_in: np.ndarray | None = None, K_out: np.ndarray | None = None
    ) -> np.ndarray:
        """State matrix of the closed loop (rotor, 4 current loops, 4 lagged currents where the
        actuator has an eddy-current lag, controller)."""
        Ap, Bp, Cp = self.plant(omega)
        Ac, Bc, Cc, Dc = self.controller.continuous()
        a = self.actuator
        Kin = gain * (np.eye(4) if K_in is None else np.asarray(K_in)) @ a.input_gain()
        Kout = np.eye(4) if K_out is None else np.asarray(K_out)
        k = self.k()[:, None]
        tau = a.lag_tau()
        nr, nc, nl = Ap.shape[0], Ac.shape[0], 4 if tau else 0
        # states: rotor x (nr), control currents i_c (4), lagged currents i_f (nl), controller x_c (nc)
        # x' = Ap x + Bp Kin h_f0 i_f ; i_c' = k (i_ref - i_c) ; i_f' = (i_c - i_f) / tau (i_f = i_c
        # without lag) ; i_ref = -(Cc x_c + Dc Kout Cp x) ; x_c' = Ac x_c + Bc Kout Cp x
        c = nr + 4 + nl  # first controller state
        A = np.zeros((c + nc, c + nc), dtype=np.result_type(Kin, Kout, float))
        A[:nr, :nr] = Ap
        A[:nr, nr + nl : nr + nl + 4] = Bp @ Kin * self.h_f()[None, :]
        A[nr : nr + 4, :nr] = -k * (Dc @ Kout @ Cp)
        A[nr : nr + 4, nr : nr + 4] = -k * np.eye(4)
        A[nr : nr + 4, c:] = -k * Cc
        if nl:
            A[nr + 4 : c, nr : nr + 4] = np.eye(4) / tau
            A[nr + 4 : c, nr + 4 : c] = -np.eye(4) / tau
        A[c:, :nr] = Bc @ Kout @ Cp
        A[c:, c:] = Ac
        return A

    def poles(self, omega: float, gain: float = 1.0, **kw) -> np.ndarray:
        """Closed-loop poles [rad/s], sorted by real part (least stable last)."""
        p = np.linalg.eigvals(self.closed_loop_matrix(omega, gain, **kw))
        return p[np.argsort(p.real)]

    def is_stable(self, omega: float, gain: float = 1.0, **kw) -> bool:
        return bool(np.max(self.poles(omega, gain, **kw).real) < 0.0)

    # ---- python-control objects --------------------------------------------------------
    def plant_ss(self, omega: float):
        """R(s) as a python-control ``StateSpace`` (F_cur [N] -> y [m], 4x4)."""
        import control

        A, B, C = self.plant(omega)
        return control.ss(A, B, C, np.zeros((4, 4)))

    def actuator_ss(self):
        """K_act G_b(s) (with the lag) as a ``StateSpace`` (i_ref [A] -> F_cur [N])."""
        import control

        a = self.actuator
        k = np.diag(self.k())
        G = control.ss(-k, k, a.input_gain() * self.h_f()[None, :], np.zeros((4, 4)))
        tau = a.lag_tau()
        if tau:
            G = G * control.ss(-np.eye(4) / tau, np.eye(4) / tau, np.eye(4), np.zeros((4, 4)))
        return G

    def open_loop_ss(
        self, omega: float, cut: str = "input", K_in: np.ndarray | None = None, K_out: np.ndarray | None = None
    ):
        """The open loop of :meth:`open_loop` as a ``StateSpace`` (series connection)."""
        import control

        Kin = control.ss([], [], [], np.eye(4) if K_in is None else np.asarray(K_in))
        Kout = control.ss([], [], [], np.eye(4) if K_out is None else np.asarray(K_out))
        G, C, R = self.actuator_ss(), self.controller.to_control(), self.plant_ss(omega)
        if cut == "input":
            return Kin * G * C * Kout * R
        if cut == "output":
            return Kout * R * Kin * G * C
        raise ValueError(f"cut must be 'input' or 'output', got {cut!r}")

    def closed_loop_ss(self, omega: float, gain: float = 1.0):
        """Disturbance forces at the bearings F_d [N] -> sensor displacements y [m], negative feedback."""
        import control

        return control.feedback(self.plant_ss(omega), gain * self.actuator_ss() * self.controller.to_control(), sign=-1)

    # ---- frequency responses ------------------------------------------------------------
    def plant_response(self, omega: float, w: np.ndarray) -> np.ndarray:
        """R(jw): (len(w), 4, 4) [m/N]."""
        A, B, C = self.plant(omega)
        n = A.shape[0]
        w = np.asarray(w, float)
        out = np.empty((len(w), 4, 4), complex)
        eye = np.eye(n)
        for k in range(0, len(w), 64):  # stacked solves, 64 frequencies at a time
            jw = 1j * w[k : k + 64, None, None]
            out[k : k + 64] = C @ np.linalg.solve(jw * eye - A, B)
        return out

    def actuator_response(self, w: np.ndarray) -> np.ndarray:
        """G_b(jw) per channel [N/A] with the lag: (len(w), 4), channels 1x, 2x, 1y, 2y (the
        actuator's K_act is applied by :meth:`open_loop`)."""
        jw = 1j * np.asarray(w, float)[:, None]
        k = self.k()[None, :]
        return self.h_f()[None, :] * k / (jw + k) / (self.actuator.lag_tau() * jw + 1.0)

    def open_loop(
        self,
        omega: float,
        w: np.ndarray,
        cut: str = "input",
        K_in: np.ndarray | None = None,
        K_out: np.ndarray | None = None,
    ) -> np.ndarray:
        """L(jw) (len(w), 4, 4) cut at the plant ``input`` (force) or ``output`` (sensor)."""
        C = self.controller.frequency_response(w)
        if cut == "output":
            return self.output_plant(omega, w, K_in, K_out) @ C
        if cut != "input":
            raise ValueError(f"cut must be 'input' or 'output', got {cut!r}")
        R = self.plant_response(omega, w)
        G = self.actuator_response(w)[:, :, None]  # diag(G_b) times what follows
        Kin = (np.eye(4) if K_in is None else np.asarray(K_in)) @ self.actuator.input_gain()
        Kout = np.eye(4) if K_out is None else np.asarray(K_out)
        return Kin @ (G * (C @ Kout @ R))

    def output_plant(
        self, omega: float, w: np.ndarray, K_in: np.ndarray | None = None, K_out: np.ndarray | None = None
    ) -> np.ndarray:
        """What the controller sees, K_out R K_in K_act G_b(jw): (len(w), 4, 4) [m/A], control-current
        reference -> sensor displacement; the open loop cut at the sensors is this times C(jw)."""
        R = self.plant_response(omega, w)
        Kin = (np.eye(4) if K_in is None else np.asarray(K_in)) @ self.actuator.input_gain()
        Kout = np.eye(4) if K_out is None else np.asarray(K_out)
        return (Kout @ R @ Kin) * self.actuator_response(w)[:, None, :]

    def with_controller(self, controller: ControllerDesign) -> LinearLoop:
        """The same loop with another controller (the plant's matrices shared, not rebuilt)."""
        out = LinearLoop(self.rotor, self.actuator, controller, self.sensor_gain, self.operating_point)
        object.__setattr__(out, "_plants", self._plants)
        return out
