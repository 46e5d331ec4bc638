"""Voltage-input AMB plant FMU slave (the MBC500 of Kim, Jung, Yang 2000): components.voltage_amb
behind FMI ports, the four axes l1, r1, l3, r3 (left/right bearing, vertical/horizontal).

Inputs e_* coil-voltage deviations [V] (clipped to +/- V_max), d_* output disturbance [m].
Outputs y_* = g_* + d_* measured gaps [m] (direct feedthrough from d_*), g_* true gap deviations
[m], gdot_* [m/s], i_* coil-current deviations [A], sat_* 1 if the axis' voltage was clipped in
the last step. Parameters: Omega spin speed [rad/s], R [Ohm], M [kg] (the Table 2 polytope;
the bias point stays), V_max [V], g0_* initial gap deviations [m]; they start at the values of
the machine the FMU was built for (its plant.toml).
"""

from __future__ import annotations

import numpy as np

from ..components.voltage_amb import AXES, VoltageAmbModel, VoltageAmbPlant
from .base import AmbSlave, bundled_model


class VoltagePlantSlave(AmbSlave):
    description = (
        "Voltage-input AMB plant: rigid rotor, two radial bearings, 4 coil voltages (Kim, Jung, Yang 2000 Eq 15-18)"
    )
    DEPENDS = {f"y_{a}": (f"d_{a}",) for a in AXES}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        data = bundled_model("plant", self.resources)
        self.plant_model = VoltageAmbModel.from_dict(data)
        m = self.plant_model
        self.in_e = self.reals("e", "input", "V", "coil-voltage deviation", AXES)
        self.in_d = self.reals("d", "input", "m", "output disturbance on the measured gap", AXES)
        self.out_y = self.reals("y", "output", "m", "measured gap deviation (g + d)", AXES)
        self.out_g = self.reals("g", "output", "m", "air-gap deviation", AXES)
        self.out_gd = self.reals("gdot", "output", "m/s", "air-gap rate", AXES)
        self.out_i = self.reals("i", "output", "A", "coil-current deviation", AXES)
        self.out_sat = self.reals(
            "sat", "output", "", "1 if the voltage was clipped in the last step, axis", AXES, flag=True
        )
        self.par_Omega = self.real("Omega", "parameter", "rad/s", 0.0, "spin speed")
        self.par_R = self.real("R", "parameter", "Ohm", m.R, "coil resistance")
        self.par_M = self.real("M", "parameter", "kg", m.M, "rotor mass (the bias point stays)")
        self.par_V = self.real("V_max", "parameter", "V", data["amplifier"]["V_max"], "amplifier voltage limit")
        self.par_g0 = [self.real(f"g0_{a}", "parameter", "m", 0.0, f"initial gap deviation {a}") for a in AXES]
        self._e = self.block(self.in_e)
        self._d = self.block(self.in_d)
        self._out = self.block(self.out_y, self.out_g, self.out_gd, self.out_i, self.out_sat)

    def build(self):
        v = self.values
        self.plant = VoltageAmbPlant(self.plant_model, v[self.par_V], v[self.par_Omega], v[self.par_R], v[self.par_M])
        self.plant.set_gaps(np.array([v[vr] for vr in self.par_g0]))

    def refresh_outputs(self):
        o = self.plant.outputs(np.array(self.values[self._d]))
        self.values[self._out] = np.concatenate(
            [o["y"], o["g"], o["gdot"], o["i"], self.plant.saturated.astype(float)]
        ).tolist()
        self._dirty = False

    def step(self, current_time, step_size):
        self.plant.step(step_size, np.array(self.values[self._e]))
        self._dirty = True
        return True
