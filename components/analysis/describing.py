"""Describing functions of the saturating actuator (Lantto 1999 Sec 2.2, Eq 7, Fig 8-10).

The nonlinear :class:`Actuator` is driven with a current reference i_ref(t) = a cos(w t),
optionally plus a high-frequency disturbance a_rel a1 cos(2 pi 500 t) (a1 = 1.37 A is the 500 Hz
amplitude that just reaches V_max), with the rotor held at the magnet centre. After settling, the
first Fourier coefficient of the force over N periods gives g(a, w) = a_f1 / a [N/A] (Eq 7; the
reference is held over each step at its mid-step value, which cancels the zero-order-hold lag);
g_rel = g / g(0, w) and g_relA = g / |g(0, w)|, where g(0, w) is the small-signal response of the
same actuator linearized at zero load: h_f (k_cf + r) / (L_dyn0 j w + k_cf + r), h_f its static
current stiffness (:meth:`Actuator.linearization`). The four axes of one actuator run four
amplitudes at once.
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
    amplitudes: list[float],
    f: float,
    a_rel: float = 0.0,
    min_time: float = 0.1,
    settle: float = 0.02,
    h: float | None = None,
    mid_step: bool = True,
) -> np.ndarray:
    """g(a, w) [N/A] for up to four amplitudes a [A] at frequency f [Hz] (Eq 7).

    ``mid_step=False`` samples the reference at the start of each step, as a co-simulation master
    applying a sine event does (used to check the FMU against this function).
    """
    if not 1 <= len(amplitudes) <= 4:
        raise ValueError("one actuator runs 1 to 4 amplitudes at once")
    T = 1.0 / f
    h, n_settle, n_per = step_grid(f, h, min_time, settle)  # a whole number of steps per period
    steps_per = int(round(T / h))
    amps = np.zeros(4)
    amps[: len(amplitudes)] = amplitudes
    act = Actuator(params)
    act.set_steady(np.zeros(4))
    w, whf = 2 * math.pi * f, 2 * math.pi * F_HF
    zero = [0.0] * 4
    acc = np.zeros(4, complex)
    n_total = (n_settle + n_per) * steps_per
    for k in range(n_total):
        t = k * h
        tm = t + 0.5 * h if mid_step else t  # mid-step reference: no half-step ZOH lag
        hf = a_rel * A1_500HZ * math.cos(whf * tm)
        i_ref = [a * math.cos(w * tm) + hf for a in amps]
        if k >= n_settle * steps_per:
            acc += np.exp(-1j * w * t) * act.force(zero)  # force at t_k
        act.step(h, i_ref, zero, zero)
    a_f1 = 2.0 * acc / (n_per * steps_per)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = a_f1 / amps
    return g[: len(amplitudes)]


def step_grid(f: float, h: float | None = None, min_time: float = 0.1, settle: float = 0.02) -> tuple[float, int, int]:
    """(step [s], settling periods, integrated periods) that :func:`first_harmonic` uses."""
    T = 1.0 / f
    steps_per = int(round(T / (h or min(2e-5, T / 200))))
    return T / steps_per, int(math.ceil(settle / T)), max(int(math.ceil(min_time / T)), 1)


def relative_response(
    params: ActuatorParams, amplitudes: list[float], f: float, a_rel: float = 0.0, **kw
) -> tuple[np.ndarray, np.ndarray]:
    """(g_rel, g_relA) for the amplitudes at frequency f (four at a time)."""
    g = np.concatenate(
        [first_harmonic(params, amplitudes[i : i + 4], f, a_rel, **kw) for i in range(0, len(amplitudes), 4)]
    )
    g0 = small_signal(params, f)
    return g / g0, g / abs(g0)


def with_vmax(params: ActuatorParams, V_max: float) -> ActuatorParams:
    return replace(params, V_max=V_max)
