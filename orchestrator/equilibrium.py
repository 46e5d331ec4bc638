"""Levitated start: the static equilibrium of our rotor + actuator + controller under gravity.

With integral action the controller settles to zero sensor displacement. The rotor's static
deflection and the bearing forces that hold it follow from the rotor alone
(:meth:`RotorModel.static_deflection`); each actuator axis then needs the constant reference
i_ref that gives that force at that magnet displacement; the controller starts at rest with
that output. Only instances of our own FMUs (model names AmbRotor, AmbActuator,
AmbController) are initialized this way; with third-party FMUs, give start values instead.
"""
from __future__ import annotations

import math

import models
from components import CHANNELS
from components.actuator import Actuator, ActuatorParams
from components.equilibrium import levitated_references
from components.rotor import RotorModel

from .errors import UserError
from .fmu import FmuInstance

# ActuatorParams field -> AmbActuator FMU parameter name (used by the levitated start and analyze)
ACTUATOR_PARAMS = {"i_bias": "i_bias", "i_max": "i_max", "V_max": "V_max", "k_cf": "k_cf", "L": "L_dyn", "r": "r",
                   "h_f0": "h_f0", "c0": "c0", "h_f00": "h_f00", "c00": "c00", "F_static": "F_static",
                   "xy_coupling": "xy_coupling"}


def _find(instances: dict[str, FmuInstance], model: str) -> FmuInstance | None:
    found = [i for i in instances.values() if i.model_name == model]
    if len(found) > 1:
        raise UserError(f"levitated start: more than one {model} instance ({', '.join(i.name for i in found)})")
    return found[0] if found else None


def levitated_start(instances: dict[str, FmuInstance]) -> dict[str, dict[str, object]]:
    """Start values {instance: {variable: value}} for a levitated start (in initialization mode)."""
    rotor = _find(instances, "AmbRotor")
    act = _find(instances, "AmbActuator")
    ctrl = _find(instances, "AmbController")
    if rotor is None or act is None:
        raise UserError("start = 'levitated' needs an AmbRotor and an AmbActuator instance; "
                        "with other FMUs set start values in [parameters] and use start = 'rest'")
    model = RotorModel.from_dict(models.load(rotor.get_value("rotor_data"), "rotor"))
    g, ang = rotor.get_value("g"), math.radians(rotor.get_value("gravity_angle"))
    params = ActuatorParams(**{k: act.get_value(v) for k, v in ACTUATOR_PARAMS.items()})
    try:
        _, _, i_ref = levitated_references(model, (g * math.cos(ang), g * math.sin(ang)), rotor.get_value("Omega"),
                                           Actuator(params, linear=act.get_value("linear")))
    except ValueError as e:
        raise UserError(f"levitated start: {e}") from None
    out: dict[str, dict[str, object]] = {rotor.name: {"start_levitated": True},
                                         act.name: {f"i_ref0_{c}": float(i_ref[k]) for k, c in enumerate(CHANNELS)}}
    if ctrl is not None:
        out[ctrl.name] = {f"u0_{c}": float(i_ref[k]) for k, c in enumerate(CHANNELS)}
    return out
