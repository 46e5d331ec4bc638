"""Linear plant FMU slave: any plant of components.benchmark_plants behind FMI ports named by
its model (e.g. the Wie-Bernstein two-mass system: inputs u, w [N], outputs y, z, x1 [m]).

The machine's ``lti_plant`` data names the model and its parameter values; each model parameter
is an FMU parameter starting at that value (a run file or .ssd may change it, e.g. the spring
constant k over the benchmark's uncertainty range), and ``x0_<state>`` sets the initial state.
Each doStep advances the plant exactly for the inputs held over the step (zero-order hold).
"""

from __future__ import annotations

import numpy as np

from ..components.plants.definitions import definition
from ..components.plants.lti_plant import LtiPlant
from .base import AmbSlave, bundled_model


class LtiPlantSlave(AmbSlave):
    description = "Linear plant (amb-cosim benchmark plants), exact zero-order-hold steps"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        data = bundled_model("lti_plant", self.resources)
        self.plant_def = definition(data["model"])
        self.description = self.plant_def.description
        nominal = self.plant_def.model(dict(data["parameters"]))
        self.in_u = [self.real(p.name, "input", p.unit, 0.0, p.description) for p in nominal.inputs]
        self.out_y = [self.real(p.name, "output", p.unit, 0.0, p.description) for p in nominal.outputs]
        self.par = {
            p.name: self.real(p.name, "parameter", p.unit, data["parameters"][p.name], p.description)
            for p in self.plant_def.parameters
        }
        self.par_x0 = [
            self.real(f"x0_{s.name}", "parameter", s.unit, 0.0, f"initial {s.description}") for s in nominal.states
        ]
        self.DEPENDS = {o: d for o, d in nominal.feedthrough.items() if d}
        self._in = self.block(self.in_u)
        self._out = self.block(self.out_y)

    def build(self):
        v = self.values
        model = self.plant_def.model({n: v[vr] for n, vr in self.par.items()})
        self.plant = LtiPlant(model, [v[vr] for vr in self.par_x0])

    def refresh_outputs(self):
        self.values[self._out] = self.plant.outputs(np.array(self.values[self._in])).tolist()
        self._dirty = False

    def step(self, current_time, step_size):
        self.plant.step(step_size, np.array(self.values[self._in]))
        self._dirty = True
        return True
