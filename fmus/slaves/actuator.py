"""Actuator FMU slave: amplifiers + UP/DOWN electromagnets of components.actuator (SI units).

Inputs i_ref_* [A], p_* [m], v_* [m/s]. Outputs F_* total force [N] (direct feedthrough from
p_* through the position stiffness), i_up_*, i_dn_* coil currents [A], V_up_*, V_dn_* coil
voltages [V], sat_* 1 where the axis hit a voltage or current limit during the last step,
stator_contact_1/2 1 while an end is on the stator poles (the air gap closed: a hard stop).
Parameter ``linear`` selects Eq 2-3 of Lantto (1999) instead of the saturating model;
``force_factor_*``, ``xy_coupling`` and ``eddy_lag_deg`` are the uncertain input gain K_in of
Sec 3.3 (see components.actuator). The
parameters start at the values of the machine the FMU was built for (its actuator.toml).
"""

from __future__ import annotations

import numpy as np

from ..components import CHANNELS
from ..components.actuator import PARAMETERS, Actuator, ActuatorParams, check
from .base import AmbSlave, bundled_model
from .fmi import Boolean, Causality, Status, Variability


class ActuatorSlave(AmbSlave):
    description = "AMB power amplifier + electromagnets, 4 axes, voltage/current saturation (Lantto 1999 Sec 2.1-2.2)"
    #: the force of an axis feeds through from both axes of its end: the position stiffness (the
    #: x-y coupling mixes the axes) and the stator contact (radial displacement, its velocity)
    DEPENDS = {f"F_{c}": tuple(f"{q}_{c[0]}{a}" for q in ("p", "v") for a in ("x", "y")) for c in CHANNELS}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = self.defaults = ActuatorParams.from_dict(bundled_model("actuator", self.resources))
        self.in_i = [self.real(f"i_ref_{c}", "input", "A", 0.0, f"control-current reference {c}") for c in CHANNELS]
        self.in_p = [self.real(f"p_{c}", "input", "m", 0.0, f"rotor displacement at magnet {c}") for c in CHANNELS]
        self.in_v = [self.real(f"v_{c}", "input", "m/s", 0.0, f"rotor velocity at magnet {c}") for c in CHANNELS]
        self.out_F = [self.real(f"F_{c}", "output", "N", 0.0, f"total magnet force {c}") for c in CHANNELS]
        self.out_iu = [self.real(f"i_up_{c}", "output", "A", 0.0, f"UP coil current {c}") for c in CHANNELS]
        self.out_id = [self.real(f"i_dn_{c}", "output", "A", 0.0, f"DOWN coil current {c}") for c in CHANNELS]
        self.out_Vu = [self.real(f"V_up_{c}", "output", "V", 0.0, f"UP coil voltage {c}") for c in CHANNELS]
        self.out_Vd = [self.real(f"V_dn_{c}", "output", "V", 0.0, f"DOWN coil voltage {c}") for c in CHANNELS]
        self.out_sat = [
            self.real(
                f"sat_{c}", "output", "", 0.0, f"1 if axis {c} hit a voltage/current limit in the last step", flag=True
            )
            for c in CHANNELS
        ]
        self.out_stator = [
            self.real(
                f"stator_contact_{k}",
                "output",
                "",
                0.0,
                f"1 while end {k} is at or beyond the air gap (on the stator poles)",
                flag=True,
            )
            for k in (1, 2)
        ]
        P = lambda name, unit, val, desc, tunable=False: self.real(name, "parameter", unit, val, desc, tunable)
        self.par = {
            field: P(q.name, q.unit, getattr(d, field), q.description, q.tunable) for field, q in PARAMETERS.items()
        }
        self.par_ff = [
            P(
                f"force_factor_{c}",
                "",
                d.force_factor[k],
                f"force factor of axis {c} (a diagonal element of K_in, Lantto Sec 3.3: 0.5-1.5)",
            )
            for k, c in enumerate(CHANNELS)
        ]
        self.in_i0 = [
            P(f"i_ref0_{c}", "A", 0.0, f"reference the currents start in steady state for, {c}") for c in CHANNELS
        ]
        self.linear = False
        self.register_variable(
            Boolean(
                "linear",
                causality=Causality.parameter,
                variability=Variability.fixed,
                description="true: linearized Eq 2-3 (h_f0, c0, no saturation); false: saturating magnets",
            )
        )
        self.variable_inductance = d.variable_inductance
        self.register_variable(
            Boolean(
                "variable_inductance",
                causality=Causality.parameter,
                variability=Variability.fixed,
                description="nonlinear model: dynamic inductance falls with the coil current (Fig 6)",
            )
        )
        self.si_units.update({"linear": "", "variable_inductance": ""})
        self._tunable = {self.par["i_max"], self.par["V_max"], self.par["k_cf"]}
        self._in = self.block(self.in_i, self.in_p, self.in_v)
        self._p = self.block(self.in_p)
        self._v = self.block(self.in_v)
        self._out = self.block(
            self.out_F, self.out_iu, self.out_id, self.out_Vu, self.out_Vd, self.out_sat, self.out_stator
        )

    def _params(self) -> ActuatorParams:
        v = self.values
        kw = {k: v[vr] for k, vr in self.par.items()}
        return ActuatorParams(
            saturation_order=self.defaults.saturation_order,
            i_fmax=self.defaults.i_fmax,
            variable_inductance=bool(self.variable_inductance),
            force_factor=tuple(float(v[vr]) for vr in self.par_ff),
            **kw,
        )

    def build(self):
        self.act = Actuator(self._params(), linear=bool(self.linear))
        self.act.set_steady(np.array([self.values[vr] for vr in self.in_i0]))

    def _after_set(self, vrs):
        if self._ready and not self._tunable.isdisjoint(vrs):
            p = self._params()
            try:
                check(p)
            except ValueError as e:
                self.log(f"{self.instance_name}: {e}", Status.error)
                raise
            self.act.p = p

    def refresh_outputs(self):
        a = self.act
        self.values[self._out] = (
            a.force(self.values[self._p], self.values[self._v]).tolist()
            + a.coil_currents().tolist()
            + list(a.V_coil)
            + list(a.sat)
            + list(a.stator_flags)
        )
        self._dirty = False

    def step(self, current_time, step_size):
        u = self.values[self._in]
        self.act.step(step_size, u[0:4], u[4:8], u[8:12])
        self._dirty = True
        return True
