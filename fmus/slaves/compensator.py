"""Unbalance-compensator FMU slave: components.compensator behind FMI ports (SI units).

Inputs y_* measured displacements [m], beta rotation angle [rad] (the phase reference; the speed
is measured from its rate, like Lantto's (1999) pulse-timing sine-cosine generator), enable / freeze /
reset flags (1 = on; reset acts on a rising edge). Outputs yc_* = y + Re(u_S e^{j beta}) [m] for
the position controller (direct feedthrough from y and beta), the synchronous components y_S
and the compensation u_S (real and imaginary parts) [m], and the number of updates so far.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..components import CHANNELS
from ..components.compensator import CompensatorParams, UnbalanceCompensator
from .base import AmbSlave, bundled_model
from .fmi import Status


class CompensatorSlave(AmbSlave):
    description = "Adaptive open-loop unbalance compensator (Lantto 1999 Sec 4.2-4.3)"
    DEPENDS = {f"yc_{c}": (f"y_{c}", "beta") for c in CHANNELS}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.in_y = [self.real(f"y_{c}", "input", "m", 0.0, f"measured displacement {c}") for c in CHANNELS]
        self.in_beta = self.real("beta", "input", "rad", 0.0, "rotation angle (phase reference)")
        self.in_enable = self.real("enable", "input", "", 1.0, "1 = compensation adapts, 0 = off (u_S held)")
        self.in_freeze = self.real("freeze", "input", "", 0.0, "1 = hold u_S")
        self.in_reset = self.real("reset", "input", "", 0.0, "rising edge: u_S = 0")
        self.out_yc = [self.real(f"yc_{c}", "output", "m", 0.0, f"compensated displacement {c}") for c in CHANNELS]
        self.out_ys = [
            self.real(f"yS_{p}_{c}", "output", "m", 0.0, f"synchronous component of yc {c}, {p}")
            for p in ("re", "im")
            for c in CHANNELS
        ]
        self.out_us = [
            self.real(f"uS_{p}_{c}", "output", "m", 0.0, f"compensation u_S {c}, {p}")
            for p in ("re", "im")
            for c in CHANNELS
        ]
        self.out_speed = self.real("speed", "output", "Hz", 0.0, "speed measured from the phase rate")
        self.out_n = self.real("updates", "output", "", 0.0, "number of u_S updates")
        self.params = CompensatorParams.from_dict(bundled_model("compensator", self.resources))
        machine = bundled_model("machine", self.resources).get("controller", {})
        self.par_Ts = self.real("Ts", "parameter", "s", machine.get("sample_period", 0.0), "sample period")
        self.par_start = self.real(
            "start_speed", "parameter", "Hz", self.params.start_speed, "compensation runs above this speed", True
        )
        self._in = self.block(self.in_y)
        self._out = self.block(self.out_yc, self.out_ys, self.out_us, [self.out_speed, self.out_n])
        self._reset_prev = 0.0

    def build(self):
        v = self.values
        self.comp = UnbalanceCompensator(replace(self.params, start_speed=v[self.par_start]), v[self.par_Ts])

    def _after_set(self, vrs):
        if self._ready:
            v = self.values
            c = self.comp
            c.enabled, c.frozen = v[self.in_enable] >= 0.5, v[self.in_freeze] >= 0.5
            if v[self.in_reset] >= 0.5 and self._reset_prev < 0.5:
                c.reset()
            self._reset_prev = v[self.in_reset]
            if self.par_start in vrs:
                c.params = replace(c.params, start_speed=v[self.par_start])

    def refresh_outputs(self):
        v = self.values
        c = self.comp
        yc = c.output(np.array(v[self._in]), v[self.in_beta])
        self.values[self._out] = (
            yc.tolist()
            + c.y_S.real.tolist()
            + c.y_S.imag.tolist()
            + c.u_S.real.tolist()
            + c.u_S.imag.tolist()
            + [c.speed, float(c.updates)]
        )
        self._dirty = False

    def step(self, current_time, step_size):
        try:
            self.comp.step(step_size, np.array(self.values[self._in]), self.values[self.in_beta])
        except ValueError as e:
            self.log(str(e), Status.error)
            return False
        self._dirty = True
        return True
