"""Rotor FMU slave: the modal rotor of components.rotor behind FMI ports (SI units).

Inputs F_1x..F_2y bearing forces [N], Fd_1x..Fd_2y disturbance forces at the bearings [N],
Omega speed [rad/s]. Outputs y_* sensor displacements [m] (the true ones times the parameters
``sensor_gain_*``, Lantto's K_out), p_* magnet displacements [m],
v_* magnet velocities [m/s], beta rotation angle [rad], contact_1/2 retainer contact flags.
No direct feedthrough. The retainer bearings (components.retainer) sit at the magnet locations;
their contact force is simulated when ``retainer_stiffness`` > 0 (off by default).

The rotor is the one of the machine the FMU was built for (its rotor.toml): any number of
modes, one ``unbalance_<plane>`` / ``unbalance_<plane>_phase`` parameter pair per balancing
plane (``planes_balancing``, or 1..m for the m columns of B_bal), the retainer clearance and
radius of the data as start values.
"""

from __future__ import annotations

import math

import numpy as np

from ..components import CHANNELS
from ..components.retainer import RetainerBearings
from ..components.rotor import Rotor, RotorModel
from .base import AmbSlave, bundled_model
from .fmi import Boolean, Causality, Variability


class RotorSlave(AmbSlave):
    description = "Modal AMB rotor (Lantto 1999 Eq 8, no bearing stiffness), exact ZOH stepping"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        data = bundled_model("rotor", self.resources)
        self.model = RotorModel.from_dict(data)
        planes = [str(p) for p in data.get("planes_balancing", range(1, self.model.B_bal.shape[1] + 1))]
        if len(planes) != self.model.B_bal.shape[1]:
            raise ValueError(
                f"rotor data: {len(planes)} planes_balancing for {self.model.B_bal.shape[1]} columns of B_bal"
            )
        self.in_F = [self.real(f"F_{c}", "input", "N", 0.0, f"bearing force at end {c[0]}, +{c[1]}") for c in CHANNELS]
        self.in_Fd = [
            self.real(f"Fd_{c}", "input", "N", 0.0, f"external disturbance force at bearing {c[0]}, +{c[1]}")
            for c in CHANNELS
        ]
        self.in_Omega = self.real("Omega", "input", "rad/s", 0.0, "rotational speed")
        self.out_y = [self.real(f"y_{c}", "output", "m", 0.0, f"sensor displacement {c}") for c in CHANNELS]
        self.out_p = [self.real(f"p_{c}", "output", "m", 0.0, f"displacement at magnet {c}") for c in CHANNELS]
        self.out_v = [self.real(f"v_{c}", "output", "m/s", 0.0, f"velocity at magnet {c}") for c in CHANNELS]
        self.out_beta = self.real("beta", "output", "rad", 0.0, "rotation angle")
        self.out_contact = [
            self.real(
                f"contact_{k}", "output", "", 0.0, f"1 while end {k} is at or beyond the retainer clearance", flag=True
            )
            for k in (1, 2)
        ]
        self.par_g = self.real("g", "parameter", "m/s2", 9.81, "gravitational acceleration (0 = no gravity)")
        self.par_gdir = self.real(
            "gravity_angle", "parameter", "deg", -90.0, "direction of gravity in the x-y plane from +x (-90 = along -y)"
        )
        self.par_u = []
        for k in planes:
            self.par_u.append(
                (
                    self.real(
                        f"unbalance_{k}", "parameter", "kg.m", 0.0, f"unbalance magnitude in balancing plane {k}"
                    ),
                    self.real(
                        f"unbalance_{k}_phase",
                        "parameter",
                        "deg",
                        0.0,
                        f"unbalance angle in plane {k} at beta = 0, from +x",
                    ),
                )
            )
        self.par_ret = {
            "clearance": self.real(
                "retainer_clearance",
                "parameter",
                "m",
                data.get("retainer_clearance", 0.0),
                "retainer bearing radial clearance (0 = no retainer)",
            ),
            "stiffness": self.real(
                "retainer_stiffness",
                "parameter",
                "N/m",
                0.0,
                "retainer contact stiffness (0 = contact reported, not simulated)",
            ),
            "damping": self.real("retainer_damping", "parameter", "N.s/m", 0.0, "retainer contact damping"),
            "friction": self.real("retainer_friction", "parameter", "", 0.1, "retainer friction coefficient"),
            "radius": self.real(
                "retainer_radius",
                "parameter",
                "m",
                data.get("retainer_radius", 0.0),
                "rotor radius at the retainer (friction torque)",
            ),
        }
        self.par_wres = self.real(
            "omega_resolution",
            "parameter",
            "rad/s",
            0.0,
            "speed grid of the discretization during speed changes (0 = exact)",
        )
        self.par_sg = [
            self.real(
                f"sensor_gain_{c}",
                "parameter",
                "",
                1.0,
                f"sensitivity factor of displacement sensor {c} (K_out, Lantto Sec 3.3: 0.9-1.1)",
            )
            for c in CHANNELS
        ]
        self.start_levitated = False
        self.register_variable(
            Boolean(
                "start_levitated",
                causality=Causality.parameter,
                variability=Variability.fixed,
                description="start at rest in the levitated static equilibrium (sensors at zero) under gravity",
            )
        )
        self.si_units["start_levitated"] = ""
        self._in = self.block(self.in_F, self.in_Fd)
        self._out = self.block(self.out_y, self.out_p, self.out_v, [self.out_beta], self.out_contact)

    def build(self):
        v = self.values
        model = self.model
        a = math.radians(v[self.par_gdir])
        grav = (v[self.par_g] * math.cos(a), v[self.par_g] * math.sin(a))
        unb = np.array([v[m] * np.exp(1j * math.radians(v[ph])) for m, ph in self.par_u])
        retainer = RetainerBearings(**{k: v[vr] for k, vr in self.par_ret.items()})
        self.rotor = Rotor(
            model,
            gravity=grav,
            unbalance=unb,
            omega=v[self.in_Omega],
            retainer=retainer,
            omega_resolution=v[self.par_wres],
            sensor_gain=tuple(float(v[vr]) for vr in self.par_sg),
        )
        if self.start_levitated:
            self.rotor.set_levitated()

    def refresh_outputs(self):
        r = self.rotor
        out = r.outputs().tolist()
        flags = r.retainer.contact(out[4:8], out[8:12], r.omega)[1]
        out.append(r.beta)
        self.values[self._out] = out + flags
        self._dirty = False

    def step(self, current_time, step_size):
        v = self.values
        u = v[self._in]
        self.rotor.omega = v[self.in_Omega]
        self.rotor.step(step_size, u[:4], u[4:])
        self.refresh_outputs()
        return True
