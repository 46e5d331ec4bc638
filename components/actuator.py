"""Radial AMB actuator: power amplifiers with current P-loop and UP/DOWN electromagnets.

Four axes, order 1x, 2x, 1y, 2y. Per axis the UP magnet sits on the + side and pulls the
rotor towards +, the DOWN magnet pulls towards -. Inputs per axis: control-current reference
i_ref [A], rotor displacement p [m] and velocity v [m/s] at the magnet (positive towards the UP
magnet). Output: total magnet force F [N] on the rotor, positive along +x/+y.

Two models (Lantto 1999, Sec 2.1-2.2):

``linear`` -- exactly Eq 2-3: one fictitious control current i_c per axis,
    L_dyn0 di_c/dt = k_cf (i_ref - i_c),   F = c0 p + h_f0 K_act i_c,
no saturation, no resistance, no motion voltage (K_act = I unless the unidealities below are set;
with the eddy-current lag the lagged current takes the place of i_c). Reported coil currents are i_bias +/- i_c and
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

The flux saturates with the force, so the dynamic inductance of a coil falls with its current:
L_dyn(i) = L_dyn0 dx_e/dx at x = i/s0 (``variable_inductance``, on by default; 42 mH at low
load, about 22 mH at 6.9 A, as in Fig 6). With the knee order n = 8 the force bandwidth of
Eq 4, 2 V_max / int_0^i_fmax L_dyn(i) di, is 177 Hz (Table C2); with a constant 42 mH it would
be 165 Hz. Within a step the coil inductance is taken at an estimate of the step's mid-current
(half an explicit Euler step, limited by the current the coil is heading for).

The uncertain input gain of Sec 3.3 (Fig 20, Appendix A: Lantto's K_in), off by default, in both
models: ``eddy_lag_deg`` delays the force-producing current behind the coil current by a
first-order lag with that phase at ``eddy_lag_frequency`` (eddy currents and hysteresis, about
5 deg; the motion voltage still uses the coil current); ``force_factor`` scales each axis's force
(the diagonal of K_in, 0.5-1.5 in Sec 3.3): in the linear model the current term h_f0 i only
(the position stiffness is part of the rotor model and is not uncertain, Sec 3.3), in the
nonlinear model the force law of both magnets of the axis (k_m, a stronger or weaker magnet:
current and position stiffness alike); ``xy_coupling`` adds that fraction of one axis's force to
the other axis of the same end (the off-diagonal elements (1,3), (2,4) of K_in, below 10 %). In
the linear model K_act = X diag(force_factor), X the coupling matrix, acts on h_f0 i only.

The stator is a hard stop (``air_gap``, the mechanical air gap): where the radial displacement
of an end reaches it, the poles push back with ``stator_stiffness`` and ``stator_damping``
(:meth:`Actuator.stator_contact`; flagged only where the stiffness is 0), in both models. The
reluctance law itself has a finite limit as its effective gap closes (the flux saturates:
F -> k_m x_s^2, dF/di -> 0), used where the rotor is within s0 of a pole face (s0 = 0.519 mm may
be below the mechanical gap, 0.55 mm for the Lantto magnets).

Within a step the inputs are held (zero-order hold). Each coil is integrated exactly: in the
linear and the voltage-saturated regime the coil equation is a first-order linear ODE with a
closed-form solution, and the instant of leaving voltage saturation is solved for in closed
form, so the result does not depend on the step size except through the held inputs and the
motion voltage (evaluated at the start of the step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Parameter:
    """How one :class:`ActuatorParams` constant is exposed as a parameter of the actuator FMU."""

    name: str  # the FMU parameter's name
    unit: str  # SI
    description: str
    tunable: bool = False  # may change during a run


#: ActuatorParams field -> its FMU parameter, in the FMU's order: read by the actuator slave (which
#: registers them; the native build's model header comes from that slave's modelDescription) and by
#: the AMB layer (the levitated start and analyze read an instance's constants back by these names)
PARAMETERS = {
    "i_bias": Parameter("i_bias", "A", "bias current"),
    "i_max": Parameter("i_max", "A", "coil current limit", True),
    "V_max": Parameter("V_max", "V", "amplifier voltage limit", True),
    "k_cf": Parameter("k_cf", "V/A", "current feedback coefficient", True),
    "L": Parameter("L_dyn", "H", "dynamic coil inductance"),
    "r": Parameter("r", "Ohm", "coil circuit resistance (nonlinear model)"),
    "h_f0": Parameter("h_f0", "N/A", "current stiffness of the linear model (Eq 2-3)"),
    "c0": Parameter("c0", "N/m", "position stiffness of the linear model (Eq 2-3)"),
    "h_f00": Parameter("h_f00", "N/A", "zero-load current stiffness of the magnets (nonlinear model)"),
    "c00": Parameter("c00", "N/m", "zero-load position stiffness of the magnets (nonlinear model)"),
    "F_static": Parameter("F_static", "N", "static force of one magnet at i_max, nominal gap (nonlinear model)"),
    "eddy_lag_deg": Parameter("eddy_lag_deg", "deg", "current-to-force phase lag at eddy_lag_frequency (0 = off)"),
    "eddy_lag_frequency": Parameter("eddy_lag_frequency", "Hz", "frequency of the eddy-current lag"),
    "xy_coupling": Parameter("xy_coupling", "", "force cross-coupling x <-> y of one end (0 = off)"),
    "air_gap": Parameter("air_gap", "m", "mechanical air gap: radial stop at the stator poles (0 = none)"),
    "stator_stiffness": Parameter(
        "stator_stiffness", "N/m", "contact stiffness of the stator poles (0 = contact flagged, not simulated)"
    ),
    "stator_damping": Parameter("stator_damping", "N.s/m", "contact damping of the stator poles"),
}


@dataclass(frozen=True)
class ActuatorParams:
    """Amplifier and magnet constants (SI). No defaults: every number comes from a machine's
    actuator.toml (the two unidealities are off unless given)."""

    i_bias: float  # [A]
    i_max: float  # [A]
    V_max: float  # [V]
    k_cf: float  # [V/A]
    L: float  # [H]   dynamic inductance L_dyn0
    r: float  # [ohm]
    h_f0: float  # [N/A] linear model current stiffness
    c0: float  # [N/m] linear model position stiffness
    h_f00: float  # [N/A] zero-load current stiffness of the real magnets
    c00: float  # [N/m] zero-load position stiffness of the real magnets
    F_static: float  # [N]   one magnet at i_max, nominal gap
    saturation_order: float  # [-]   sharpness n of the flux-saturation knee
    variable_inductance: bool
    i_fmax: float  # [A]   loaded-magnet current at F_max (Eq 4)
    eddy_lag_deg: float = 0.0  # [deg] current-to-force phase lag at eddy_lag_frequency (0 = off)
    eddy_lag_frequency: float = 0.0  # [Hz]  where that lag is reached (needed when the lag is on)
    xy_coupling: float = 0.0  # [-]  force cross-coupling between the x and y axes of one end (0 = off)
    force_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # [-] per axis 1x, 2x, 1y, 2y
    air_gap: float = 0.0  # [m]   mechanical air gap: the stator poles (0 = no stator stop)
    stator_stiffness: float = 0.0  # [N/m] contact stiffness of the poles (0 = contact flagged, not simulated)
    stator_damping: float = 0.0  # [N s/m] contact damping (while the rotor moves into the poles)

    def input_gain(self) -> np.ndarray:
        """K_act (4x4): X diag(force_factor), the static part of Lantto's K_in the actuator
        applies to its current force (X: 1 on the diagonal, xy_coupling at (1x,1y), (2x,2y))."""
        k = self.xy_coupling
        X = np.eye(4)
        X[0, 2] = X[2, 0] = X[1, 3] = X[3, 1] = k
        return X * np.asarray(self.force_factor, float)[None, :]

    def lag_tau(self) -> float:
        """Time constant [s] of the eddy-current lag (0 = no lag): tan(lag) / (2 pi f_lag)."""
        if not self.eddy_lag_deg:
            return 0.0
        return math.tan(math.radians(self.eddy_lag_deg)) / (2 * math.pi * self.eddy_lag_frequency)

    @classmethod
    def from_dict(cls, d: dict) -> ActuatorParams:
        """From a ``models/<machine>/actuator.toml`` dict."""
        s, lin, nl = d["supply"], d["linear"], d["nonlinear"]
        return cls(
            i_bias=s["i_bias"],
            i_max=s["i_max"],
            V_max=s["V_max"],
            k_cf=s["k_cf"],
            L=s["L_dyn0"],
            r=s["r"],
            h_f0=lin["h_f0"],
            c0=lin["c0"],
            h_f00=nl["h_f00"],
            c00=nl["c00"],
            F_static=nl["F_static"],
            saturation_order=nl["saturation_order"],
            variable_inductance=nl["variable_inductance"],
            i_fmax=nl["i_fmax"],
            eddy_lag_deg=nl.get("eddy_lag_deg", 0.0),
            eddy_lag_frequency=nl.get("eddy_lag_frequency", 0.0),
            xy_coupling=nl.get("xy_coupling", 0.0),
            air_gap=nl.get("gap", 0.0),
            stator_stiffness=d.get("stator", {}).get("stiffness", 0.0),
            stator_damping=d.get("stator", {}).get("damping", 0.0),
        )


def check(p: ActuatorParams) -> None:
    """Refuse constants no actuator can have (ValueError naming the parameter and the value)."""
    positive = {
        "i_max": p.i_max,
        "V_max": p.V_max,
        "k_cf": p.k_cf,
        "L_dyn": p.L,
        "h_f0": p.h_f0,
        "h_f00": p.h_f00,
        "c00": p.c00,
        "F_static": p.F_static,
        "saturation_order": p.saturation_order,
    }
    for name, v in positive.items():
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"actuator: {name} must be a positive finite number, got {v!r}")
    for name, v in {
        "r": p.r,
        "c0": p.c0,
        "eddy_lag_deg": p.eddy_lag_deg,
        "xy_coupling": abs(p.xy_coupling),
        "air_gap": p.air_gap,
        "stator_stiffness": p.stator_stiffness,
        "stator_damping": p.stator_damping,
    }.items():
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"actuator: {name} must be a finite number >= 0, got {v!r}")
    if len(p.force_factor) != 4 or not all(math.isfinite(f) and f > 0 for f in p.force_factor):
        raise ValueError(f"actuator: force_factor must be four positive finite numbers, got {p.force_factor!r}")
    if not 0 < p.i_bias < p.i_max:
        raise ValueError(f"actuator: i_bias must lie in (0, i_max = {p.i_max}), got {p.i_bias!r}")
    if p.eddy_lag_deg and not p.eddy_lag_frequency > 0.0:
        raise ValueError("actuator: eddy_lag_deg is set but eddy_lag_frequency is not (a positive frequency [Hz])")
    if not p.eddy_lag_deg < 90.0:
        raise ValueError(f"actuator: eddy_lag_deg must be below 90 deg (a first-order lag), got {p.eddy_lag_deg!r}")


def nonlinear_constants(p: ActuatorParams) -> tuple[float, float, float]:
    """(s0 [m], k_m [N m^2/A^2], x_s [A/m]) of the nonlinear force law.

    With F_coil = k_m (i/(s0-p))^2 and bias linearization F = F_up - F_dn:
    h_f = 4 k_m i_bias / s0^2, c = 4 k_m i_bias^2 / s0^3, hence s0 = h_f i_bias / c and
    k_m = h_f s0^2 / (4 i_bias). x_s solves k_m x_e(i_max/s0)^2 = F_static.
    """
    s0 = p.h_f00 * p.i_bias / p.c00
    k_m = p.h_f00 * s0**2 / (4.0 * p.i_bias)
    x = p.i_max / s0
    xe = math.sqrt(p.F_static / k_m)
    if xe >= x:
        raise ValueError(f"F_static {p.F_static} N needs no saturation (unsaturated force {k_m * x * x:.0f} N)")
    n = p.saturation_order
    x_s = x / ((x / xe) ** n - 1.0) ** (1.0 / n)
    return s0, k_m, x_s


class Actuator:
    """Stepping 4-axis actuator. ``linear`` selects Eq 2-3; otherwise the saturating model.

    Coil arrays have 8 entries: UP 1x, 2x, 1y, 2y, then DOWN 1x, 2x, 1y, 2y. The per-coil
    arithmetic is scalar Python: for 8 coils it is faster than numpy's per-call overhead.
    """

    def __init__(self, params: ActuatorParams, linear: bool = False):
        check(params)
        self.p = params
        self.linear = linear
        self.s0, self.k_m, self.x_s = nonlinear_constants(params)
        self.i_c = np.zeros(4)  # linear model state [A]
        self.i_f = np.zeros(4)  # linear model: force-producing (lagged) current [A]
        self.i_coil = [params.i_bias] * 8  # nonlinear state [A]
        self.V_coil = [0.0] * 8  # last coil voltages [V]
        self.sat = [0.0] * 4  # 1 where an axis hit a voltage/current limit in the last step
        self._dfdi_at = None  # (pos, dF/di per coil) of the last force() call
        self._L_step = [params.L] * 8  # inductance each coil used in the last step [H]
        self.i_force = list(self.i_coil)  # force-producing currents (eddy-current lag) [A]
        self.stator_flags = [0.0, 0.0]  # 1 while an end is at or beyond the air gap

    # ---- force law ------------------------------------------------------------------
    def coil_force(self, i: float, gap: float) -> tuple[float, float]:
        """Force of one magnet [N] at coil current ``i`` [A] and air gap ``gap`` [m], and dF/di [N/A]."""
        if gap <= 0.0:  # the limit gap -> 0+: the flux saturated, F = k_m x_s^2, dF/di = 0
            return (self.k_m * self.x_s * self.x_s if i > 0.0 else 0.0), 0.0
        n = self.p.saturation_order
        x = i / gap
        rx = (x / self.x_s) ** n
        den = (1.0 + rx) ** (1.0 / n)
        xe = x / den
        return self.k_m * xe * xe, 2.0 * self.k_m * xe / (den * (1.0 + rx) * gap)

    def inductance(self, i: float) -> float:
        """Dynamic inductance of a coil at current ``i`` [A] (nominal gap) [H]."""
        if not self.p.variable_inductance:
            return self.p.L
        n = self.p.saturation_order
        r = (max(i, 0.0) / self.s0 / self.x_s) ** n
        return self.p.L / ((1.0 + r) ** (1.0 / n) * (1.0 + r))

    def force_bandwidth(self) -> float:
        """Eq 4: w_fmax = 2 / t0, t0 = (1/V_max) int_0^i_fmax L_dyn(i) di, returned in Hz."""
        p = self.p
        if p.variable_inductance:  # int L0 dx_e/dx di = L0 s0 x_e(i_fmax/s0)
            x = p.i_fmax / self.s0
            flux = p.L * self.s0 * x / (1.0 + (x / self.x_s) ** p.saturation_order) ** (1.0 / p.saturation_order)
        else:
            flux = p.L * p.i_fmax
        return 2.0 * p.V_max / flux / (2.0 * math.pi)

    def _forces(self, currents, pos) -> tuple[list[float], list[float]]:
        """(force per axis [N], dF/di per coil [N/A]) for coil currents and displacements."""
        s0, cf = self.s0, self.coil_force
        up = [cf(currents[k], s0 - pos[k]) for k in range(4)]
        dn = [cf(currents[4 + k], s0 + pos[k]) for k in range(4)]
        F = [up[k][0] - dn[k][0] for k in range(4)]
        dfdi = [u[1] for u in up] + [d[1] for d in dn]
        f = self.p.force_factor
        if f != (1.0, 1.0, 1.0, 1.0):  # k_m per axis: both magnets of the axis
            F = [F[k] * f[k] for k in range(4)]
            dfdi = [dfdi[c] * f[c & 3] for c in range(8)]
        return F, dfdi

    def _couple(self, F: list[float]) -> list[float]:
        """X-Y cross-coupling per end: F_x += k F_y, F_y += k F_x (channels 1x, 2x, 1y, 2y)."""
        k = self.p.xy_coupling
        if k == 0.0:
            return F
        return [F[0] + k * F[2], F[1] + k * F[3], F[2] + k * F[0], F[3] + k * F[1]]

    def _linear_force(self, pos, i) -> np.ndarray:
        """Eq 2-3 with K_act: c0 p + h_f0 K_act i [N]."""
        p = self.p
        if p.xy_coupling == 0.0 and p.force_factor == (1.0, 1.0, 1.0, 1.0):
            return p.c0 * np.asarray(pos, float) + p.h_f0 * np.asarray(i, float)
        return p.c0 * np.asarray(pos, float) + p.h_f0 * np.array(
            self._couple([float(x) * f for x, f in zip(i, p.force_factor)])
        )

    def stator_contact(self, pos, vel) -> tuple[list[float], list[float]]:
        """(contact force of the stator poles per axis [N], contact flag per end): where the radial
        displacement r of an end reaches the air gap, F = -(k (r - gap) + c max(v_r, 0)) p / r
        (``stator_stiffness``, ``stator_damping``; flagged only when the stiffness is 0)."""
        p = self.p
        F, flags = [0.0] * 4, [0.0, 0.0]
        if p.air_gap <= 0.0:
            return F, flags
        for e in (0, 1):  # end 1: axes 1x, 1y; end 2: 2x, 2y
            x, y = float(pos[e]), float(pos[e + 2])
            r = math.hypot(x, y)
            if r >= p.air_gap:
                flags[e] = 1.0
                if p.stator_stiffness > 0.0:
                    vr = (x * float(vel[e]) + y * float(vel[e + 2])) / r
                    fn = p.stator_stiffness * (r - p.air_gap) + p.stator_damping * max(vr, 0.0)
                    F[e], F[e + 2] = -fn * x / r, -fn * y / r
        return F, flags

    def force(self, pos, vel=None) -> np.ndarray:
        """Total force per axis [N] at the present currents, displacements ``pos`` [m] and (for the
        stator contact's damping) velocities ``vel`` [m/s]: the magnets' and the stator poles'."""
        if self.linear:
            F = self._linear_force(pos, self.i_f if self.p.eddy_lag_deg else self.i_c)
        else:
            pos = [float(x) for x in pos]
            Fm, dfdi = self._forces(self.i_force if self.p.eddy_lag_deg else self.i_coil, pos)
            if self.p.eddy_lag_deg:
                dfdi = self._forces(self.i_coil, pos)[1]
            self._dfdi_at = (pos, dfdi)  # reused by step() for the same state and position
            F = np.array(self._couple(Fm))
        if self.p.air_gap > 0.0:
            Fs, self.stator_flags = self.stator_contact(pos, vel if vel is not None else [0.0] * 4)
            if self.stator_flags != [0.0, 0.0]:
                F = F + np.array(Fs)
        return F

    def coil_currents(self) -> np.ndarray:
        """[i_up(4), i_dn(4)] [A]."""
        if self.linear:
            return np.concatenate([self.p.i_bias + self.i_c, self.p.i_bias - self.i_c])
        return np.array(self.i_coil)

    # ---- static and initial state ---------------------------------------------------
    def coil_reference(self, i_ref) -> list[float]:
        """Per-coil current reference clip(i_bias +/- i_ref, 0, i_max) [A], UP then DOWN."""
        b, m = self.p.i_bias, self.p.i_max
        r = [float(x) for x in i_ref]
        return [min(max(b + x, 0.0), m) for x in r] + [min(max(b - x, 0.0), m) for x in r]

    def steady_currents(self, i_ref) -> list[float]:
        """Coil currents the P-loop settles to for a constant reference and a still rotor."""
        p = self.p
        return [min(max(p.k_cf * r / (p.k_cf + p.r), 0.0), p.i_max) for r in self.coil_reference(i_ref)]

    def set_steady(self, i_ref) -> None:
        """Initialize the current states at their steady state for the reference ``i_ref``."""
        i_ref = np.asarray(i_ref, float)
        self.i_c = i_ref.copy()
        self.i_f = i_ref.copy()
        self.i_coil = self.steady_currents(i_ref)
        self._L_step = [self.inductance(i) for i in self.i_coil]
        self.i_force = list(self.i_coil)
        ref = self.coil_reference(i_ref)
        self.V_coil = [self.p.k_cf * (r - i) for r, i in zip(ref, self.i_coil)]
        self.sat = [0.0] * 4

    def static_force(self, i_ref, pos) -> np.ndarray:
        """Steady-state force [N] for a held reference and a still rotor at ``pos`` [m]."""
        if self.linear:
            return self._linear_force(pos, i_ref)
        return np.array(self._couple(self._forces(self.steady_currents(i_ref), pos)[0]))

    # ---- stepping -------------------------------------------------------------------
    def step(self, h: float, i_ref, pos, vel) -> None:
        """Advance the coil currents by ``h`` [s] with i_ref [A], p [m], v [m/s] held."""
        p = self.p
        if self.linear:
            a = math.exp(-h * p.k_cf / p.L)
            i_ref = np.asarray(i_ref, float)
            i_c0 = self.i_c
            self.i_c = i_ref + (i_c0 - i_ref) * a
            if p.eddy_lag_deg:  # the lag as in the nonlinear model below
                tau = p.lag_tau()
                ea = math.exp(-h / tau)
                eb = tau / h * (1.0 - ea)
                self.i_f = self.i_c + (self.i_f - i_c0) * ea + (i_c0 - self.i_c) * eb
            dv = p.k_cf * (i_ref - self.i_c)
            self.V_coil = dv.tolist() + (-dv).tolist()
            return
        ref = self.coil_reference(i_ref)
        k_cf, r, Vm, imax = p.k_cf, p.r, p.V_max, p.i_max
        cached = self._dfdi_at
        pos = [float(x) for x in pos]
        vel = [float(x) for x in vel]
        dfdi = cached[1] if cached is not None and cached[0] == pos else self._forces(self.i_coil, pos)[1]
        self._dfdi_at = None

        def advance(i0: float, rc: float, e: float, L: float) -> tuple[float, float, bool]:
            """Closed-form coil update over h with inductance L: (current, voltage, limited)."""
            V0 = k_cf * (rc - i0)
            i_mid, t_sat, sat = i0, 0.0, abs(V0) > Vm
            if sat:
                # saturated: L di/dt = Vs - e - r i  ->  i_inf + (i0 - i_inf) exp(-r t/L)
                Vs = Vm if V0 > 0.0 else -Vm
                i_inf = (Vs - e) / r
                ratio = (rc - Vs / k_cf - i_inf) / (i0 - i_inf)  # where |k_cf (ref - i)| = V_max
                t_sat = min(-(L / r) * math.log(ratio), h) if 0.0 < ratio < 1.0 else h
                i_mid = i_inf + (i0 - i_inf) * math.exp(-t_sat * r / L)
            # linear regime: L di/dt = k_cf ref - e - (k_cf + r) i  ->  exact exponential
            i_ss = (k_cf * rc - e) / (k_cf + r)
            i1 = i_ss + (i_mid - i_ss) * math.exp(-(h - t_sat) * (k_cf + r) / L)
            if i1 <= 0.0:
                i1, sat = 0.0, True
            elif i1 >= imax:
                i1, sat = imax, True
            V1 = k_cf * (rc - i1)
            if V1 >= Vm or V1 <= -Vm:
                V1, sat = (Vm if V1 > 0.0 else -Vm), True
            return i1, V1, sat

        variable = p.variable_inductance
        ind = self.inductance
        L_prev = self._L_step
        i_new, V_new, hit = [0.0] * 8, [0.0] * 8, [False] * 8
        for c in range(8):
            k = c & 3
            i0 = self.i_coil[c]
            e = dfdi[c] * (vel[k] if c < 4 else -vel[k])  # motion voltage [V]
            rc = ref[c]
            if variable:
                # inductance at an estimate of the step's mid-current: half an explicit step,
                # not beyond the current the coil is heading for
                # (slope with the inductance of the previous step; exact enough for an estimate)
                V0 = min(max(k_cf * (rc - i0), -Vm), Vm)
                i_half = i0 + 0.5 * h * (V0 - r * i0 - e) / L_prev[c]
                i_ss = (k_cf * rc - e) / (k_cf + r)
                i_half = min(i_half, max(i0, i_ss)) if i_half > i0 else max(i_half, min(i0, i_ss))
                L_prev[c] = L_mid = ind(i_half)
                i_new[c], V_new[c], hit[c] = advance(i0, rc, e, L_mid)
            else:
                i_new[c], V_new[c], hit[c] = advance(i0, rc, e, p.L)
        if p.eddy_lag_deg:
            # first-order lag of the force-producing current: tau = tan(lag)/(2 pi f_lag), driven
            # by the coil current interpolated linearly over the step (exact for that input)
            tau = p.lag_tau()
            a = math.exp(-h / tau)
            b = tau / h * (1.0 - a)
            self.i_force = [i1 + (f - i0) * a + (i0 - i1) * b for f, i0, i1 in zip(self.i_force, self.i_coil, i_new)]
        self.i_coil, self.V_coil = i_new, V_new
        self.sat = [1.0 if (hit[k] or hit[k + 4]) else 0.0 for k in range(4)]

    def channel_linearization(
        self, i_ref, pos, dp: float = 1e-8
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(h_f [N/A], c [N/m], k [1/s], motion) per channel 1x, 2x, 1y, 2y at held references
        ``i_ref`` [A] and a still rotor at ``pos`` [m], in the form of Eq 3, G_b = h_f k / (s + k).

        Each coil's small-signal current follows L(i) di/dt = k_cf (i_ref - i) - r i - e: DC gain
        k_cf / (k_cf + r), pole (k_cf + r) / L(i). h_f is the DC gain of the channel's force
        (both magnets, with their own dF/di at their currents and gaps), c its derivative in the
        position with the currents held; k matches the high-frequency asymptote of the two
        magnets' sum, k_cf sum(dF/di / L) / h_f, so (k_cf + r) / L(i) when the magnets are alike
        (at zero load, exact). ``motion`` (4 x 2 x 2: per channel, UP and DOWN coil, (g [N/m],
        k_c [1/s])) is what the motion voltage e = (dF/di) dp/dt adds: each coil's force changes
        by -g s / (s + k_c) p, g = (dF/di)^2 / L(i), k_c = (k_cf + r) / L(i) -- a damping
        (dF/di)^2 / (k_cf + r) at low frequencies, a stiffness g at high ones, where the flux
        cannot follow the gap. The force factors and the x-y coupling are left to
        ``ActuatorParams.input_gain``.
        """
        p = self.p
        i_coil = self.steady_currents(i_ref)
        dc = p.k_cf / (p.k_cf + p.r)
        h_f, c, k = np.zeros(4), np.zeros(4), np.zeros(4)
        motion = np.zeros((4, 2, 2))
        for ch in range(4):
            x = float(pos[ch])
            up, dn = i_coil[ch], i_coil[4 + ch]
            h_up, h_dn = self.coil_force(up, self.s0 - x)[1], self.coil_force(dn, self.s0 + x)[1]
            h_f[ch] = dc * (h_up + h_dn)
            F = [self.coil_force(up, self.s0 - y)[0] - self.coil_force(dn, self.s0 + y)[0] for y in (x - dp, x + dp)]
            c[ch] = (F[1] - F[0]) / (2 * dp)
            k[ch] = p.k_cf * (h_up / self.inductance(up) + h_dn / self.inductance(dn)) / h_f[ch]
            for j, (h, i) in enumerate(((h_up, up), (h_dn, dn))):
                motion[ch, j] = (h * h / self.inductance(i), (p.k_cf + p.r) / self.inductance(i))
        return h_f, c, k, motion

    def linearization(
        self, i_ref: float = 0.0, pos: float = 0.0, di: float = 1e-4, dp: float = 1e-8
    ) -> tuple[float, float]:
        """(h_f [N/A], c [N/m]) of the 1x axis at a static reference and position, by differences."""

        def F(i, x):
            return self.static_force(np.array([i, 0.0, 0.0, 0.0]), np.array([x, 0.0, 0.0, 0.0]))[0]

        h_f = (F(i_ref + di, pos) - F(i_ref - di, pos)) / (2 * di)
        c = (F(i_ref, pos + dp) - F(i_ref, pos - dp)) / (2 * dp)
        return h_f, c
