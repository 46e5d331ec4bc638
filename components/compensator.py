"""Adaptive open-loop unbalance compensator (Lantto 1999 Sec 4.2-4.3, Eq 37-43, Fig 36/39).

Channel order 1x, 2x, 1y, 2y. At every sample (period Ts) with phase gamma (the rotation angle):

* compensated signals for the position controller: yc = y + Re(u_S e^{j gamma}) [m];
* synchronous components of yc: y_S = 2 G_L(yc e^{-j gamma}) with the low-pass G_L of Eq 38
  (discretized by zero-order hold, applied to real and imaginary parts);
* every ``interval`` seconds, while the speed is above ``start_speed`` and not frozen:
  u_S <- u_S - k_unb(speed) y_S (Eq 40 with a scalar k_unb scheduled by speed band).

With the loop closed, y_S follows y_S(n+1) = (I - k_unb S(j Omega)) y_S(n), S the output
sensitivity (Eq 41-43): stable when all eigenvalues of I - k_unb (I + L)^-1 are in the unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import cont2discrete


@dataclass(frozen=True)
class CompensatorParams:
    """Settings of a machine's compensator.toml (no defaults here)."""

    f_filter: float  # [Hz]  low-pass of the synchronous detection (Eq 38)
    zeta_filter: float  # [-]
    interval: float  # [s]   update interval
    start_speed: float  # [Hz]  compensation runs above this speed
    bands: tuple  # ((from [Hz], |k_unb|, arg k_unb [deg]), ...) by speed band

    @classmethod
    def from_dict(cls, d: dict) -> CompensatorParams:
        return cls(
            f_filter=d["filter"]["f"],
            zeta_filter=d["filter"]["zeta"],
            interval=d["update"]["interval"],
            start_speed=d["update"]["start_speed"],
            bands=tuple((b["from"], b["k_abs"], b["k_deg"]) for b in sorted(d["bands"], key=lambda b: b["from"])),
        )

    def k_unb(self, speed_hz: float) -> complex:
        """Scheduled feedback coefficient at a speed [Hz] (0 below the first band)."""
        k = 0j
        for f0, mag, deg in self.bands:
            if abs(speed_hz) >= f0:
                k = mag * complex(math.cos(math.radians(deg)), math.sin(math.radians(deg)))
        return k


@dataclass
class UnbalanceCompensator:
    params: CompensatorParams
    Ts: float  # [s] sample period
    u_S: np.ndarray = field(default_factory=lambda: np.zeros(4, complex))  # compensation [m]
    enabled: bool = True
    frozen: bool = False

    def __post_init__(self):
        w = 2 * math.pi * self.params.f_filter
        A = np.array([[0.0, 1.0], [-w * w, -2 * self.params.zeta_filter * w]])
        B = np.array([[0.0], [w * w]])
        C = np.array([[1.0, 0.0]])
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((1, 1))), self.Ts, method="zoh")
        self.Ad, self.Bd, self.Cd, self.Dd = Ad, Bd[:, 0], Cd[0], float(Dd[0, 0])
        self.xf = np.zeros((2, 8))  # filter states for Re and Im of 4 channels
        self.n_update = max(int(round(self.params.interval / self.Ts)), 1)
        self.k = 0
        self.y_S = np.zeros(4, complex)
        self.updates = 0
        self.speed = 0.0  # [Hz] measured from the phase rate
        self._beta_prev = None

    def output(self, y: np.ndarray, gamma: float) -> np.ndarray:
        """yc = y + Re(u_S e^{j gamma}) [m]."""
        return y + (self.u_S * complex(math.cos(gamma), math.sin(gamma))).real

    def update(self, y: np.ndarray, gamma: float, speed_hz: float) -> None:
        """One sample: demodulate, filter, and every interval adapt u_S."""
        yc = self.output(y, gamma)
        c, s = math.cos(gamma), math.sin(gamma)
        z = np.concatenate([yc * c, -yc * s])  # yc e^{-j gamma}: real, imaginary
        yf = self.Cd @ self.xf + self.Dd * z
        self.xf = self.Ad @ self.xf + np.outer(self.Bd, z)
        self.y_S = 2.0 * (yf[:4] + 1j * yf[4:])
        self.k += 1
        if (
            self.k % self.n_update == 0
            and self.enabled
            and not self.frozen
            and abs(speed_hz) >= self.params.start_speed
        ):
            self.u_S = self.u_S - self.params.k_unb(speed_hz) * self.y_S
            self.updates += 1

    def step(self, h: float, y: np.ndarray, beta: float) -> None:
        """Advance ``h`` [s] (whole samples) with y [m] held and the phase from beta [rad].

        The speed is measured from the rate of beta between calls (like Lantto's (1999) pulse-timing
        sine-cosine generator), and the phase advances at that speed within the step.
        """
        n = round(h / self.Ts)
        if n < 1 or abs(n * self.Ts - h) > 1e-9 * h + 1e-15:
            raise ValueError(f"step {h} s is not a multiple of the sample period Ts = {self.Ts} s")
        if self._beta_prev is not None:
            self.speed = (beta - self._beta_prev) / h / (2 * math.pi)
        self._beta_prev = beta
        w = 2 * math.pi * self.speed
        for k in range(n):
            self.update(y, beta + w * k * self.Ts, self.speed)

    def reset(self) -> None:
        self.u_S = np.zeros(4, complex)
