"""Describing functions of the saturating actuator (Lantto 1999 Sec 2.2, Eq 7, Fig 8-10).

The nonlinear :class:`Actuator` is driven with a current reference i_ref(t) = a cos(w t),
optionally plus a high-frequency disturbance a_rel a1 cos(2 pi 500 t) (a1 = 1.37 A is the 500 Hz
amplitude that just reaches V_max), with the rotor held at the magnet centre. After settling, the
first Fourier coefficient of the force over N periods gives g(a, w) = a_f1 / a [N/A] (Eq 7; the
reference is held over each step at its mid-step value, which cancels the zero-order-hold lag);
g_rel = g / g(0, w) and g_relA = g / |g(0, w)|, where g(0, w) is the small-signal response of the
same actuator linearized at zero load: h_f (k_cf + r) / (L_dyn0 j w + k_cf + r), h_f its static
current stiffness (:meth:`Actuator.linearization`). Every amplitude, voltage limit and
disturbance level and frequency runs at once, on numpy arrays (:class:`CoilBank`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..actuator import Actuator, ActuatorParams

A1_500HZ = 1.37  # [A] Sec 2.2: 500 Hz amplitude whose voltage swing is exactly V_max
F_HF = 500.0  # [Hz] the high-frequency disturbance of Sec 2.2


def small_signal(params: ActuatorParams, f: float) -> complex:
    """g(0, w) [N/A] of the nonlinear actuator linearized at zero load and nominal gap."""
    a = Actuator(params)
    h_f, _ = a.linearization()
    w = 2 * math.pi * f
    return h_f * (params.k_cf + params.r) / (a.inductance(params.i_bias) * 1j * w + params.k_cf + params.r)


def first_harmonic(
    params: ActuatorParams,
    amplitudes,
    f,
    a_rel=0.0,
    min_time: float = 0.1,
    settle: float = 0.02,
    h: float | None = None,
    mid_step: bool = True,
    vmax=None,
) -> np.ndarray:
    """g(a, w) [N/A] for any number of amplitudes a [A] (Eq 7), all at once.

    Each amplitude drives one axis of a bank of coil pairs with the actuator's equations
    (:class:`CoilBank`), on its own time grid (:func:`step_grid` of its frequency); the frequency
    ``f`` [Hz], ``a_rel`` (the 500 Hz disturbance level) and ``vmax`` (the voltage limit [V],
    default the actuator's) may be given per amplitude. ``mid_step=False`` samples the reference
    at the start of each step, as a co-simulation master applying a sine event does (used to
    check the FMU against this function).
    """
    amps = np.asarray(amplitudes, float).ravel()
    if not amps.size:
        raise ValueError("no amplitude given")
    freqs = np.broadcast_to(np.asarray(f, float), amps.shape)
    rel = np.broadcast_to(np.asarray(a_rel, float), amps.shape)
    grids = {fi: step_grid(fi, h, min_time, settle) for fi in set(freqs.tolist())}  # whole steps per period
    hs = np.array([grids[fi][0] for fi in freqs.tolist()])
    steps_per = np.rint(1.0 / freqs / hs).astype(int)
    first = np.array([grids[fi][1] for fi in freqs.tolist()]) * steps_per  # settled from this step on
    n_per = np.array([grids[fi][2] for fi in freqs.tolist()])
    last = first + n_per * steps_per  # integrated up to this step
    bank = CoilBank(params, np.broadcast_to(np.asarray(params.V_max if vmax is None else vmax, float), amps.shape), hs)
    w, whf = 2 * math.pi * freqs, 2 * math.pi * F_HF
    hf_amp = rel * A1_500HZ
    disturbed = bool(np.any(hf_amp))
    acc_re, acc_im = np.zeros(amps.size), np.zeros(amps.size)  # sum of F(t_k) cos(w t_k), -F(t_k) sin(w t_k)
    start = int(first.min())
    same_window = bool(np.all(first == start) and np.all(last == last[0]))
    i_ref = np.empty(amps.size)
    for k in range(int(last.max())):
        t = k * hs
        tm = t + 0.5 * hs if mid_step else t  # mid-step reference: no half-step ZOH lag
        np.multiply(amps, np.cos(w * tm), out=i_ref)
        if disturbed:
            i_ref += hf_amp * np.cos(whf * tm)
        if k >= start:
            F = bank.force()  # force at t_k
            if not same_window:
                F = np.where((k >= first) & (k < last), F, 0.0)
            wt = w * t
            acc_re += F * np.cos(wt)
            acc_im -= F * np.sin(wt)
        bank.step(i_ref)
    a_f1 = 2.0 * (acc_re + 1j * acc_im) / (n_per * steps_per)
    with np.errstate(invalid="ignore", divide="ignore"):
        return a_f1 / amps


def power(x: np.ndarray, n: float) -> np.ndarray:
    """``x ** n``; for a whole ``n`` by repeated squaring (numpy's power takes a whole exponent
    as any other, some 25 times as long as the multiplications on an array; the result differs
    in the last bits)."""
    if n != int(n) or not 1 <= n <= 64:
        return x**n
    n, out, base = int(n), None, x
    while True:
        if n & 1:
            out = base.copy() if out is None else out * base
        n >>= 1
        if not n:
            return out
        base = base * base


def root(x: np.ndarray, n: float) -> np.ndarray:
    """``x ** (1 / n)``; for ``n`` a power of two by repeated square roots (as :func:`power`)."""
    if n != int(n) or not 1 <= n <= 64 or int(n) & (int(n) - 1):
        return x ** (1.0 / n)
    out = x
    for _ in range(int(n).bit_length() - 1):
        out = np.sqrt(out)
    return out


class CoilBank:
    """Axes of the saturating actuator with the rotor held at the magnet centre, any number at
    once: per axis an upper and a lower coil, each the current-controlled coil of
    :meth:`Actuator.step` (the same closed-form update, voltage and current limits, dynamic
    inductance, eddy-current lag) on numpy arrays, the motion voltage zero. Every axis has the
    force factor of axis 1x and no x-y coupling (that couples axes, not amplitudes). ``vmax``:
    the voltage limit of each axis [V], ``h`` its step [s]."""

    def __init__(self, params: ActuatorParams, vmax: np.ndarray, h: np.ndarray):
        self.p = params
        self.act = act = Actuator(params)
        self.Vm = np.concatenate([vmax, vmax])
        self.h = np.concatenate([h, h])
        self.n = n = vmax.size
        i0 = act.steady_currents(np.zeros(4))[0]  # every coil at the steady current of no reference
        self.i = np.full(2 * n, i0)
        self.L_prev = np.full(2 * n, act.inductance(i0))
        self.i_force = self.i.copy()
        self._rc = np.empty(2 * n)  # the coils' references

    def inductance(self, i: np.ndarray) -> np.ndarray:
        p, act = self.p, self.act
        if not p.variable_inductance:
            return np.full_like(i, p.L)
        n = p.saturation_order
        r = power(np.maximum(i, 0.0) / act.s0 / act.x_s, n)
        return p.L / (root(1.0 + r, n) * (1.0 + r))

    def force(self) -> np.ndarray:
        """Force per axis [N] (upper minus lower magnet) at the present currents."""
        act, n = self.act, self.p.saturation_order
        x = (self.i_force if self.p.eddy_lag_deg else self.i) / act.s0
        xe = x / root(1.0 + power(x / act.x_s, n), n)
        F = act.k_m * xe * xe
        half = F.size // 2
        ff = self.p.force_factor[0]
        return (F[:half] - F[half:]) * ff if ff != 1.0 else F[:half] - F[half:]

    def step(self, i_ref: np.ndarray) -> None:
        """Advance every coil by its axis' step with the axes' references ``i_ref`` [A] held."""
        p, n = self.p, self.n
        k_cf, r, imax, Vm, h = p.k_cf, p.r, p.i_max, self.Vm, self.h
        rc = self._rc
        np.clip(p.i_bias + i_ref, 0.0, imax, out=rc[:n])
        np.clip(p.i_bias - i_ref, 0.0, imax, out=rc[n:])
        i0 = self.i
        i_ss = (k_cf * rc - 0.0) / (k_cf + r)
        V0 = k_cf * (rc - i0)
        if p.variable_inductance:
            i_half = i0 + 0.5 * h * (np.minimum(np.maximum(V0, -Vm), Vm) - r * i0 - 0.0) / self.L_prev
            i_half = np.where(
                i_half > i0, np.minimum(i_half, np.maximum(i0, i_ss)), np.maximum(i_half, np.minimum(i0, i_ss))
            )
            self.L_prev = L = self.inductance(i_half)
        else:
            L = np.full_like(i0, p.L)
        i_mid, t_sat = i0, 0.0
        s = np.flatnonzero(np.abs(V0) > Vm)  # the coils at their voltage limit for part of the step
        if s.size:
            Ls, i0s, hs = L[s], i0[s], h[s]
            Vs = np.where(V0[s] > 0.0, Vm[s], -Vm[s])
            i_inf = (Vs - 0.0) / r
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = (rc[s] - Vs / k_cf - i_inf) / (i0s - i_inf)
                inside = (ratio > 0.0) & (ratio < 1.0)
                t_in = np.minimum(-(Ls / r) * np.log(np.where(inside, ratio, 0.5)), hs)
            i_mid, t_sat = i0.copy(), np.zeros_like(i0)
            t_sat[s] = ts = np.where(inside, t_in, hs)
            i_mid[s] = i_inf + (i0s - i_inf) * np.exp(-ts * r / Ls)
        i1 = i_ss + (i_mid - i_ss) * np.exp(-(h - t_sat) * (k_cf + r) / L)
        np.clip(i1, 0.0, imax, out=i1)
        if p.eddy_lag_deg:
            tau = p.lag_tau()
            a = np.exp(-h / tau)
            b = tau / h * (1.0 - a)
            self.i_force = i1 + (self.i_force - i0) * a + (i0 - i1) * b
        self.i = i1


def step_grid(f: float, h: float | None = None, min_time: float = 0.1, settle: float = 0.02) -> tuple[float, int, int]:
    """(step [s], settling periods, integrated periods) that :func:`first_harmonic` uses."""
    T = 1.0 / f
    steps_per = int(round(T / (h or min(2e-5, T / 200))))
    return T / steps_per, int(math.ceil(settle / T)), max(int(math.ceil(min_time / T)), 1)


def relative_response(params: ActuatorParams, amplitudes, f, a_rel=0.0, **kw) -> tuple[np.ndarray, np.ndarray]:
    """(g_rel, g_relA) for the amplitudes (all at once; ``f``, ``a_rel`` and ``vmax`` per
    amplitude or shared, as in :func:`first_harmonic`)."""
    g = first_harmonic(params, amplitudes, f, a_rel, **kw)
    freqs = np.broadcast_to(np.asarray(f, float), g.shape)
    at = {fi: small_signal(params, fi) for fi in set(freqs.tolist())}
    g0 = np.array([at[fi] for fi in freqs.tolist()])
    return g / g0, g / abs(g0)


def with_vmax(params: ActuatorParams, V_max: float) -> ActuatorParams:
    return replace(params, V_max=V_max)
