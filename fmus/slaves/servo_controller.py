"""Integral-servo state-feedback FMU slave (Kim, Jung, Yang 2000, Eq 19-25): the machine's
``servo`` data (F, G, Ts, method) as a discrete controller.

Inputs: the plant's states g_*, gdot_*, i_* [m, m/s, A] (axes l1, r1, l3, r3), the measured
gaps y_* [m] and the references r_* [m]. Outputs e_* coil-voltage deviations [V],
e = gain (F x + G v) with v the integrated error r - y, discretized at Ts (direct feedthrough
from the states). The outputs carry the design's sign (u = F x + G v, Eq 21).
"""

from __future__ import annotations

from scipy.signal import cont2discrete

from ..components.controllers.lti import DiscreteLti, integral_state_feedback
from ..components.voltage_amb import AXES
from .base import bundled_model
from .sampled import SampledControllerSlave


class ServoControllerSlave(SampledControllerSlave):
    description = "Integral-servo state feedback u = F x + G v, v' = r - y (Kim, Jung, Yang 2000 Eq 19-25)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.servo = bundled_model("servo", self.resources)
        ins = (
            [(f"g_{a}", "m", "gap deviation") for a in AXES]
            + [(f"gdot_{a}", "m/s", "gap rate") for a in AXES]
            + [(f"i_{a}", "A", "coil-current deviation") for a in AXES]
            + [(f"y_{a}", "m", "measured gap") for a in AXES]
            + [(f"r_{a}", "m", "reference gap") for a in AXES]
        )
        self.in_u = [self.real(n, "input", u, 0.0, f"{d} {n.split('_')[-1]}") for n, u, d in ins]
        self.out_e = [self.real(f"e_{a}", "output", "V", 0.0, f"coil-voltage deviation {a}") for a in AXES]
        self.par_gain = self.real("gain", "parameter", "", 1.0, "factor multiplying every output", tunable=True)
        self.DEPENDS = {f"e_{a}": tuple(n for n, _, _ in ins[:12]) for a in AXES}
        self._in = self.block(self.in_u)
        self._out = self.block(self.out_e)

    def build(self):
        s = self.servo
        A, B, C, D, _ = cont2discrete(integral_state_feedback(s["F"], s["G"]), s["Ts"], method=s["method"])
        self.ctrl = DiscreteLti(A, B, C, D, s["Ts"], gain=self.values[self.par_gain])
