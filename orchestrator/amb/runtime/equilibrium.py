"""``start = "levitated"``: the static equilibrium of our rotor + actuator + controller under gravity.

With integral action the controller settles to zero sensor displacement. The rotor's static
deflection and the bearing forces that hold it follow from the rotor alone
(:meth:`RotorModel.static_deflection`, with the rotor data the rotor FMU carries); each actuator
axis then needs the constant reference i_ref that gives that force at that magnet displacement
(the actuator FMU's own parameter values); the controller starts at rest with that output.
Only instances of our own FMUs (model names AmbRotor, AmbActuator, AmbController) are
initialized this way; for anyone's FMUs use the engine's ``start = "settle"``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ....components import CHANNELS
from ....components.actuator import PARAMETERS, Actuator, ActuatorParams
from ....components.equilibrium import levitated_references
from ....components.rotor import RotorModel
from ....fmus.packaging.bundle import carried_data
from ...engine.errors import UserError
from ...engine.load.fmu import FmuInstance


def find(instances: Mapping[str, FmuInstance], model: str, what: str) -> FmuInstance | None:
    """The one instance of our FMU ``model`` (e.g. AmbRotor), or None."""
    found = [i for i in instances.values() if i.model_name == model]
    if len(found) > 1:
        raise UserError(f"{what}: more than one {model} instance ({', '.join(i.name for i in found)})")
    return found[0] if found else None


def actuator_params(act: FmuInstance) -> ActuatorParams:
    """The actuator constants an AmbActuator instance runs with (its parameter values now)."""
    nl = carried_data(act.path, "actuator")["nonlinear"]
    return ActuatorParams(
        saturation_order=nl["saturation_order"],
        i_fmax=nl["i_fmax"],
        variable_inductance=bool(act.get_value("variable_inductance")),
        force_factor=tuple(float(act.get_value(f"force_factor_{c}")) for c in CHANNELS),
        **{field: act.get_value(q.name) for field, q in PARAMETERS.items()},
    )


def levitated_start(instances: Mapping[str, FmuInstance]) -> dict[str, dict[str, object]]:
    """Start values {instance: {variable: value}} for a levitated start (in initialization mode)."""
    rotor = find(instances, "AmbRotor", "levitated start")
    act = find(instances, "AmbActuator", "levitated start")
    ctrl = find(instances, "AmbController", "levitated start")
    if rotor is None or act is None:
        raise UserError(
            "start = 'levitated' needs our AmbRotor and AmbActuator FMUs (it solves their equilibrium); "
            "with other FMUs use start = 'settle' (any FMUs) or 'rest'"
        )
    model = RotorModel.from_dict(carried_data(rotor.path, "rotor"))
    g, ang = rotor.get_value("g"), math.radians(rotor.get_value("gravity_angle"))
    try:
        _, _, i_ref = levitated_references(
            model,
            (g * math.cos(ang), g * math.sin(ang)),
            rotor.get_value("Omega"),
            Actuator(actuator_params(act), linear=act.get_value("linear")),
        )
    except ValueError as e:
        raise UserError(f"levitated start: {e}") from None
    out: dict[str, dict[str, object]] = {
        rotor.name: {"start_levitated": True},
        act.name: {f"i_ref0_{c}": float(i_ref[k]) for k, c in enumerate(CHANNELS)},
    }
    if ctrl is not None:
        out[ctrl.name] = {f"u0_{c}": float(i_ref[k]) for k, c in enumerate(CHANNELS)}
    return out
