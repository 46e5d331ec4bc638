"""Radial AMB actuator: power amplifiers with current P-loop and UP/DOWN electromagnets.

Four axes, order 1x, 2x, 1y, 2y. Per axis the UP magnet sits on the + side and pulls the
rotor towards +, the DOWN magnet pulls towards -. Inputs per axis: control-current reference
i_ref [A], rotor displacement p [m] and velocity v [m/s] at the magnet (positive towards the UP
magnet). Output: total magnet force F [N] on the rotor, positive along +x/+y.

Two models (Lantto 1999, Sec 2.1-2.2):

``linear`` -- exactly Eq 2-3: one fictitious control current i_c per axis,
    L_dyn0 di_c/dt = k_cf (i_ref - i_c),   F = c0 p + h_f0 i_c,
no saturation, no resistance, no motion voltage. Reported coil currents are i_bias +/- i_c and
coil voltages +/- k_cf (i_ref - i_c).

``nonlinear`` -- two real coils per axis. Amplifier reference per coil clip(i_bias +/- i_ref,
0, i_max); coil voltage V = clip(k_cf (i_coil_ref - i), -V_max, V_max); coil circuit
L di/dt = V - r i - e with motion voltage e = (dF_coil/di) dp/dt (+ for UP, - for DOWN: it is
the back EMF implied by the force law); coil current held in [0, i_max]. Force of one magnet

    F_coil = k_m x_e^2,   x = i / (s0 -/+ p),   x_e = x / (1 + (x/x_s)^n)^(1/n),

a reluctance law with effective gap s0 and a flux-saturation knee x_s. F = F_up - F_dn.
Constants (see :func:`nonlinear_constants`): s0 = h_f00 i_bias / c00 and k_m = h_f00 s0^2 /
(4 i_bias) from the zero-load linearization of Sec 4.2 (h_f00 = 340 N/A, c00 = 1.8e6 N/m);
x_s such that one magnet at i_max and nominal gap gives the static load capacity F_static.

Within a step the inputs are held (zero-order hold). Each coil is integrated exactly: in the
linear and the voltage-saturated regime the coil equation is a first-order linear ODE with a
closed-form solution, and the instant of leaving voltage saturation is solved for in closed
form, so the result does not depend on the step size except through the held inputs and the
motion voltage (evaluated at the start of the step).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ActuatorParams:
    """Amplifier and magnet constants (SI)."""

    i_bias: float = 2.75     # [A]
    i_max: float = 10.0      # [A]
    V_max: float = 150.0     # [V]
    k_cf: float = 200.0      # [V/A]
    L: float = 0.042         # [H]   dynamic inductance L_dyn0
    r: float = 1.0           # [ohm]
    h_f0: float = 280.0      # [N/A] linear model current stiffness
    c0: float = 2.3e6        # [N/m] linear model position stiffness
    h_f00: float = 340.0     # [N/A] zero-load current stiffness of the real magnets
    c00: float = 1.8e6       # [N/m] zero-load position stiffness of the real magnets
    F_static: float = 1550.0 # [N]   one magnet at i_max, nominal gap
    saturation_order: float = 4.0

    @classmethod
    def from_dict(cls, d: dict) -> "ActuatorParams":
        """From a ``models/<machine>/actuator.toml`` dict."""
        s, lin, nl = d["supply"], d["linear"], d["nonlinear"]
        return cls(i_bias=s["i_bias"], i_max=s["i_max"], V_max=s["V_max"], k_cf=s["k_cf"],
                   L=s["L_dyn0"], r=s["r"], h_f0=lin["h_f0"], c0=lin["c0"],
                   h_f00=nl["h_f00"], c00=nl["c00"], F_static=nl["F_static"],
                   saturation_order=nl["saturation_order"])


def nonlinear_constants(p: ActuatorParams) -> tuple[float, float, float]:
    """(s0 [m], k_m [N m^2/A^2], x_s [A/m]) of the nonlinear force law.

    With F_coil = k_m (i/(s0-p))^2 and bias linearization F = F_up - F_dn:
    h_f = 4 k_m i_bias / s0^2, c = 4 k_m i_bias^2 / s0^3, hence s0 = h_f i_bias / c and
    k_m = h_f s0^2 / (4 i_bias). x_s solves k_m x_e(i_max/s0)^2 = F_static.
    """
    s0 = p.h_f00 * p.i_bias / p.c00
    k_m = p.h_f00 * s0 ** 2 / (4.0 * p.i_bias)
    x = p.i_max / s0
    xe = np.sqrt(p.F_static / k_m)
    if xe >= x:
        raise ValueError(f"F_static {p.F_static} N needs no saturation (unsaturated force {k_m * x * x:.0f} N)")
    n = p.saturation_order
    x_s = x / ((x / xe) ** n - 1.0) ** (1.0 / n)
    return s0, k_m, x_s


class Actuator:
    """Stepping 4-axis actuator. ``linear`` selects Eq 2-3; otherwise the saturating model."""

    def __init__(self, params: ActuatorParams = ActuatorParams(), linear: bool = False):
        self.p = params
        self.linear = linear
        self.s0, self.k_m, self.x_s = nonlinear_constants(params)
        self.i_c = np.zeros(4)                       # linear model state [A]
        self.i_coil = np.full(8, params.i_bias)      # nonlinear state [A]: UP 1x..2y, DOWN 1x..2y
        self.V_coil = np.zeros(8)                    # last coil voltages [V]
        self.sat = np.zeros(4)                       # 1 where an axis hit a voltage/current limit in the last step

    # ---- force law ------------------------------------------------------------------
    def _coil_force(self, i: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Force magnitude of each coil [N] and its derivative dF/di [N/A]."""
        n = self.p.saturation_order
        x = i / gap
        rx = (x / self.x_s) ** n
        den = (1.0 + rx) ** (1.0 / n)
        xe = x / den
        dxe_dx = 1.0 / (den * (1.0 + rx))
        return self.k_m * xe * xe, 2.0 * self.k_m * xe * dxe_dx / gap

    def _gaps(self, pos: np.ndarray) -> np.ndarray:
        g = np.concatenate([self.s0 - pos, self.s0 + pos])
        if np.any(g <= 0.0):
            raise ValueError(f"rotor displacement {np.max(np.abs(pos)):.3g} m closes the magnet air gap {self.s0:.3g} m")
        return g

    def force(self, pos: np.ndarray) -> np.ndarray:
        """Total force per axis [N] at the present currents and displacements ``pos`` [m]."""
        if self.linear:
            return self.p.c0 * pos + self.p.h_f0 * self.i_c
        f, _ = self._coil_force(self.i_coil, self._gaps(pos))
        return f[:4] - f[4:]

    def coil_currents(self) -> np.ndarray:
        """[i_up(4), i_dn(4)] [A]."""
        if self.linear:
            return np.concatenate([self.p.i_bias + self.i_c, self.p.i_bias - self.i_c])
        return self.i_coil.copy()

    # ---- static and initial state ---------------------------------------------------
    def coil_reference(self, i_ref: np.ndarray) -> np.ndarray:
        """Per-coil current reference clip(i_bias +/- i_ref, 0, i_max) [A], UP then DOWN."""
        ref = np.concatenate([self.p.i_bias + i_ref, self.p.i_bias - i_ref])
        return np.clip(ref, 0.0, self.p.i_max)

    def steady_currents(self, i_ref: np.ndarray) -> np.ndarray:
        """Coil currents the P-loop settles to for a constant reference and a still rotor."""
        ref = self.coil_reference(np.asarray(i_ref, float))
        return np.clip(self.p.k_cf * ref / (self.p.k_cf + self.p.r), 0.0, self.p.i_max)

    def set_steady(self, i_ref: np.ndarray) -> None:
        """Initialize the current states at their steady state for the reference ``i_ref``."""
        i_ref = np.asarray(i_ref, float)
        self.i_c = i_ref.copy()
        self.i_coil = self.steady_currents(i_ref)
        ref = self.coil_reference(i_ref)
        self.V_coil = self.p.k_cf * (ref - self.i_coil)
        self.sat[:] = 0.0

    def static_force(self, i_ref: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Steady-state force [N] for a held reference and a still rotor at ``pos``."""
        if self.linear:
            return self.p.c0 * pos + self.p.h_f0 * np.asarray(i_ref, float)
        i = self.steady_currents(i_ref)
        f, _ = self._coil_force(i, self._gaps(pos))
        return f[:4] - f[4:]

    # ---- stepping -------------------------------------------------------------------
    def step(self, h: float, i_ref: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> None:
        """Advance the coil currents by ``h`` [s] with i_ref [A], p [m], v [m/s] held."""
        p = self.p
        if self.linear:
            a = np.exp(-h * p.k_cf / p.L)
            self.i_c = i_ref + (self.i_c - i_ref) * a
            self.V_coil = np.concatenate([p.k_cf * (i_ref - self.i_c), -p.k_cf * (i_ref - self.i_c)])
            return
        ref = self.coil_reference(i_ref)
        _, dfdi = self._coil_force(self.i_coil, self._gaps(pos))
        e = dfdi * np.concatenate([vel, -vel])          # motion voltage [V]
        i0 = self.i_coil
        V0 = p.k_cf * (ref - i0)
        sat0 = np.abs(V0) > p.V_max
        # unsaturated regime: L di/dt = k_cf ref - e - (k_cf + r) i  -> exact exponential
        t_left = np.full(8, 0.0)
        i_mid = i0.copy()
        if np.any(sat0):
            Vs = np.where(V0 > 0.0, p.V_max, -p.V_max)
            # saturated: L di/dt = Vs - e - r i, i -> i_inf with rate r/L
            i_inf = (Vs - e) / p.r
            i_exit = ref - Vs / p.k_cf                  # where k_cf (ref - i) = +/- V_max
            ratio = (i_exit - i_inf) / (i0 - i_inf)
            with np.errstate(divide="ignore", invalid="ignore"):
                t_exit = np.where(ratio > 0.0, -(p.L / p.r) * np.log(ratio), np.inf)
            t_sat = np.where(sat0, np.minimum(np.maximum(t_exit, 0.0), h), 0.0)
            i_sat_end = i_inf + (i0 - i_inf) * np.exp(-t_sat * p.r / p.L)
            i_mid = np.where(sat0, i_sat_end, i0)
            t_left = t_sat
        tau_inv = (p.k_cf + p.r) / p.L
        i_ss = (p.k_cf * ref - e) / (p.k_cf + p.r)
        i1 = i_ss + (i_mid - i_ss) * np.exp(-(h - t_left) * tau_inv)
        i1 = np.clip(i1, 0.0, p.i_max)
        self.i_coil = i1
        V1 = np.clip(p.k_cf * (ref - i1), -p.V_max, p.V_max)
        self.V_coil = V1
        hit = sat0 | (i1 <= 0.0) | (i1 >= p.i_max) | (np.abs(V1) >= p.V_max)
        self.sat = (hit[:4] | hit[4:]).astype(float)

    def linearization(self, i_ref: float = 0.0, pos: float = 0.0, di: float = 1e-4, dp: float = 1e-8) -> tuple[float, float]:
        """(h_f [N/A], c [N/m]) of one axis at a static reference and position, by differences."""
        def F(i, x):
            return self.static_force(np.full(4, i), np.full(4, x))[0]
        h_f = (F(i_ref + di, pos) - F(i_ref - di, pos)) / (2 * di)
        c = (F(i_ref, pos + dp) - F(i_ref, pos - dp)) / (2 * dp)
        return h_f, c
