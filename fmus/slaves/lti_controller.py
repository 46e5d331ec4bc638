"""LTI controller FMU slave: components.controllers.lti behind FMI ports named by the design.

The design is the ``design.json`` the FMU carries (written by ``export_controller``): the
discrete matrices A, B, C, D, the sample period dt [s], port names, units and descriptions, the
output sign convention. Inputs and outputs are Reals; ``gain`` (tunable) multiplies the output;
``u0_<input>`` are the constant inputs the state starts in equilibrium for (0 = at rest). Each
doStep must span a whole number of samples (the input is held over them).
"""

from __future__ import annotations

import json

import numpy as np

from ..components.controllers.lti import DiscreteLti
from .base import bundle_root
from .sampled import SampledControllerSlave


class LtiControllerSlave(SampledControllerSlave):
    description = "Discrete LTI controller (exported by amb-cosim export-controller)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = self.design = json.loads((bundle_root(self.resources) / "design.json").read_text())
        self.description = d["description"]
        ins, outs = d["inputs"], d["outputs"]
        self.in_u = [self.real(p["name"], "input", p["unit"], 0.0, p["description"]) for p in ins]
        self.out_y = [self.real(p["name"], "output", p["unit"], 0.0, p["description"]) for p in outs]
        self.par_gain = self.real("gain", "parameter", "", 1.0, "factor multiplying every output", tunable=True)
        self.par_u0 = [
            self.real(
                f"u0_{p['name']}",
                "parameter",
                p["unit"],
                u0,
                f"constant {p['name']} the controller state starts in equilibrium for",
            )
            for p, u0 in zip(ins, d["steady_input"])
        ]
        D = np.asarray(d["D"], float).reshape(len(outs), len(ins))
        self.DEPENDS = {
            o["name"]: tuple(i["name"] for j, i in enumerate(ins) if D[k, j] != 0) for k, o in enumerate(outs)
        }
        self._in = self.block(self.in_u) if ins else slice(0, 0)
        self._out = self.block(self.out_y)

    def build(self):
        d, v = self.design, self.values
        n, m, p = d["states"], len(d["inputs"]), len(d["outputs"])
        mats = [
            np.asarray(d[k], float).reshape(shape)
            for k, shape in (("A", (n, n)), ("B", (n, m)), ("C", (p, n)), ("D", (p, m)))
        ]
        self.ctrl = DiscreteLti(*mats, d["dt"], gain=v[self.par_gain])
        self.ctrl.set_steady(np.array([v[vr] for vr in self.par_u0]))
