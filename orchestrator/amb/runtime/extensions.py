"""The AMB layer as engine :class:`~orchestrator.engine.run.Extensions`: our FMUs from the cache,
the ``levitated`` start, saturation, retainer- and stator-contact events, default limits (a
diverging rotor; the rotor on the stator poles), the retainer-penetration warning."""

from __future__ import annotations

from collections.abc import Mapping

from ....fmus.packaging.bundle import carried_data
from ...engine.load.fmu import FmuInstance
from ...engine.run import Extensions
from .amb_stats import AmbStats
from .equilibrium import levitated_start
from .flag_events import FlagEvents
from .our_fmus import OurFmus

#: the retainer-penetration warning: the static penetration under the magnets' load capacity,
#: as a fraction of the room between the retainer clearance and the air gap
PENETRATION = 0.5


def rotor_limits(instances: Mapping[str, FmuInstance]) -> dict[str, float | tuple[float, str]]:
    """Default limits of our FMUs: |y_*|, |p_*| <= the machine's ``[limits] clearance_multiple``
    times the rotor's retainer clearance (none when either is absent or 0); the actuator's
    ``stator_contact_*`` flags below 0.5: the run stops when the rotor reaches the stator poles
    (a run file's ``"actuator.stator_contact_*" = inf`` simulates on through the contact)."""
    out = {}
    for inst in instances.values():
        if inst.model_name == "AmbRotor":
            factor = carried_data(inst.path, "machine").get("limits", {}).get("clearance_multiple", 0.0)
            bound = factor * inst.get_value("retainer_clearance")
            if bound > 0:
                out.update({f"{inst.name}.y_*": bound, f"{inst.name}.p_*": bound})
        elif (
            inst.model_name == "AmbActuator" and "stator_contact_1" in inst.variables and inst.get_value("air_gap") > 0
        ):
            out[f"{inst.name}.stator_contact_*"] = (0.5, "the rotor on the stator poles")
    return out


def retainer_checks(instances: Mapping[str, FmuInstance]) -> list[str]:
    """A warning where a rotor's simulated retainer is so soft that the actuator's load capacity
    (``F_static``) would press the rotor more than :data:`PENETRATION` of the way from the
    retainer clearance to the air gap (static estimate F_static / retainer_stiffness)."""
    rotors = [i for i in instances.values() if i.model_name == "AmbRotor"]
    acts = [i for i in instances.values() if i.model_name == "AmbActuator" and "air_gap" in i.variables]
    out = []
    for r in rotors:
        k, c = r.get_value("retainer_stiffness"), r.get_value("retainer_clearance")
        for a in acts:
            room, F = a.get_value("air_gap") - c, a.get_value("F_static")
            if k > 0 and c > 0 and room > 0 and F / k > PENETRATION * room:
                out.append(
                    f"{r.name}.retainer_stiffness = {k:g} N/m lets {a.name}'s load capacity ({F:g} N) press the "
                    f"rotor {F / k * 1e6:.0f} um into the retainer (static estimate), more than "
                    f"{PENETRATION:.0%} of the {room * 1e6:.0f} um from the retainer clearance to the air gap: "
                    f"the rotor can reach the stator poles"
                )
    return out


def amb_extensions(fmi: int = 2, quiet: bool = True, native: bool = False) -> Extensions:
    """Extensions for runs of AMB systems with our FMUs built for FMI ``fmi`` (``native``: their native
    builds where they exist, as a run file's ``native = true`` asks)."""
    return Extensions(
        resolve=OurFmus(fmi, quiet, native),
        native_resolve=OurFmus(fmi, quiet, True),
        initializers={"levitated": levitated_start},
        observers=lambda: [FlagEvents(), AmbStats()],
        limits=rotor_limits,
        checks=retainer_checks,
    )
