"""Stability at large signal amplitudes (Lantto 1999 Sec 3.5, Eq 35, Fig 32).

With the amplifier saturated, the actuator's first-harmonic response is g_rel(a, w) times the
small-signal one. A limit cycle needs K L0 x = -x with K = diag of such factors; scaling the
numerical range phi(L0(jw)) by g_rel(a, w) tells whether -1 can be reached. For a common loop-gain
factor k, -1 lies in k g phi(L0) when -1/(k g) is in phi(L0): along the ray of direction -1/g the
set is left at radius r_max, so the smallest such gain is k = 1 / (|g| r_max). The small-signal
limit is the same with g = 1; a limit cycle is possible before small-signal instability when
some (a, w) needs a smaller k than that.

The smallest k over (a, w) is often where the ray of -1/g just grazes a range (a slightly larger
phase lag of g misses the range altogether), so it has to be searched on a fine grid of both
(:func:`limit_cycle_search`): on the few frequencies and amplitudes of Fig 9 the minimum is missed
(for the Lantto machine at 75 V: 2.71 there against 1.81 on 61 x 81 points, the co-simulation's
verdict). ``sensor_error`` draws the ranges as Lantto's Fig 29 and 32 do: the hull over the
sensor-sensitivity vertices (Sec 3.4, 10 %).
"""

from __future__ import annotations

import numpy as np

from ..actuator import ActuatorParams
from .describing import relative_response
from .loop import LinearLoop
from .margins import sensor_vertices
from .numerical_range import symmetric_hull
from .nyquist import ray_exit


def limit_cycle_gains(
    loop: LinearLoop,
    omega: float,
    freqs_hz: list[float],
    g_rel: np.ndarray,
    directions: int = 360,
    sensor_error: float = 0.0,
) -> np.ndarray:
    """k(a, w) = 1/(|g| r_max) for g_rel of shape (len(freqs), n_amplitudes); inf where unreachable."""
    w = 2 * np.pi * np.asarray(freqs_hz, float)
    L = np.stack([loop.open_loop(omega, w, "input", K_out=K) for K in sensor_vertices(sensor_error)])
    h, _ = symmetric_hull(L, directions)  # (F, D)
    out = np.full(g_rel.shape, np.inf)
    for i in range(len(w)):
        for j, g in enumerate(g_rel[i]):
            if not np.isfinite(g) or abs(g) == 0:
                continue
            r = ray_exit(h[i], -np.conj(g) / abs(g))  # direction of -1/g
            if np.isfinite(r) and r > 0:
                out[i, j] = 1.0 / (abs(g) * r)
    return out


def small_signal_limit(
    loop: LinearLoop, omega: float, freqs_hz: list[float], directions: int = 360, sensor_error: float = 0.0
) -> float:
    """Smallest common gain factor > 1 at which a (small-signal) numerical range reaches -1."""
    k = limit_cycle_gains(loop, omega, freqs_hz, np.ones((len(freqs_hz), 1)), directions, sensor_error)
    k = k[k > 1.0]
    return float(k.min()) if k.size else np.inf


def limit_cycle_search(
    params: ActuatorParams,
    loop: LinearLoop,
    vmax: float,
    freqs_hz: np.ndarray,
    amps_a: np.ndarray,
    sensor_error: float = 0.0,
    directions: int = 720,
) -> dict:
    """The smallest limit-cycle gain over every (a, w) of the grid ``amps_a`` [A] x ``freqs_hz`` [Hz]
    with the voltage limit ``vmax`` [V], at rest: {"limit_cycle_gain", "at_frequency_hz",
    "at_amplitude_a", "g_rel"} (inf and nan where no ray reaches a range)."""
    f, a = np.meshgrid(np.asarray(freqs_hz, float), np.asarray(amps_a, float), indexing="ij")
    g, _ = relative_response(params, a.ravel(), f.ravel(), 0.0, vmax=np.full(a.size, float(vmax)))
    k = limit_cycle_gains(loop, 0.0, list(f[:, 0]), g.reshape(f.shape), directions, sensor_error)
    if not np.isfinite(k).any():
        return {"limit_cycle_gain": np.inf, "at_frequency_hz": np.nan, "at_amplitude_a": np.nan, "g_rel": np.nan}
    i, j = np.unravel_index(int(np.argmin(k)), k.shape)
    return {
        "limit_cycle_gain": float(k[i, j]),
        "at_frequency_hz": float(f[i, j]),
        "at_amplitude_a": float(a[i, j]),
        "g_rel": complex(g.reshape(f.shape)[i, j]),
    }


def saturating_vibration(loop: LinearLoop, freqs_hz: np.ndarray) -> np.ndarray:
    """p_sat [m] of Lantto (1999) Eq 36 at ``freqs_hz``: the largest vibration at both rotor ends at
    once whose control voltage stays within V_max, V_max / ||G_pV(jw)||_inf with G_pV = G_rV C and
    G_rV = k_cf L_dyn s / (L_dyn s + k_cf) per channel (the infinity norm: the largest row sum)."""
    a = loop.actuator
    w = 2 * np.pi * np.asarray(freqs_hz, float)
    g_rv = a.k_cf * a.L * 1j * w / (a.L * 1j * w + a.k_cf)
    G = g_rv[:, None, None] * loop.controller.frequency_response(w)
    return a.V_max / np.abs(G).sum(axis=2).max(axis=1)
