"""Position-controller FMU slave: components.controllers.position behind FMI ports.

The designs are those of the machine the FMU was built for (its controllers.toml); the design
and Ts start at the machine's ``[controller]`` settings. Inputs y_* sensor displacements [m]; outputs i_ref_* = -gain * C y [A] (direct feedthrough
from y through the discrete D matrix). The controller samples every ``Ts`` [s]; each doStep
must span a whole number of samples (the input is held over them).
"""

from __future__ import annotations

import numpy as np

from ..components import CHANNELS
from ..components.controllers.position import ControllerDesign, PositionController
from .base import bundled_model
from .fmi import Causality, String, Variability
from .sampled import SampledControllerSlave


class ControllerSlave(SampledControllerSlave):
    description = "Discrete AMB position controller (Lantto 1999 Eq 18/20 decentralized, Eq 34 rotation-matrix MIMO)"
    DEPENDS = {f"i_ref_{c}": tuple(f"y_{k}" for k in CHANNELS) for c in CHANNELS}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.in_y = [self.real(f"y_{c}", "input", "m", 0.0, f"measured displacement {c}") for c in CHANNELS]
        self.out_i = [self.real(f"i_ref_{c}", "output", "A", 0.0, f"control-current reference {c}") for c in CHANNELS]
        self.par_gain = self.real("gain", "parameter", "", 1.0, "loop-gain factor multiplying the output", tunable=True)
        machine = bundled_model("machine", self.resources).get("controller", {})
        self.par_Ts = self.real("Ts", "parameter", "s", machine.get("sample_period", 0.0), "sample period")
        self.par_u0 = [
            self.real(f"u0_{c}", "parameter", "A", 0.0, f"output the controller starts at rest with, {c}")
            for c in CHANNELS
        ]
        self.design = machine.get("design", "")
        self.method = "tustin"
        for name, desc in (
            ("design", "controller design name in the machine's controllers.toml"),
            ("method", "discretization: tustin or zoh"),
        ):
            self.register_variable(
                String(name, causality=Causality.parameter, variability=Variability.fixed, description=desc)
            )
            self.si_units[name] = ""
        self._in = self.block(self.in_y)
        self._out = self.block(self.out_i)

    def build(self):
        designs = bundled_model("controllers", self.resources)
        if self.design not in designs:
            raise ValueError(f"unknown controller design {self.design!r}; known: {sorted(designs)}")
        d = ControllerDesign.from_dict(self.design, designs[self.design])
        v = self.values
        if v[self.par_Ts] <= 0:
            raise ValueError(f"sample period Ts must be positive, got {v[self.par_Ts]}")
        self.ctrl = PositionController(d, v[self.par_Ts], self.method, gain=v[self.par_gain])
        self.ctrl.set_steady(np.array([v[vr] for vr in self.par_u0]))
