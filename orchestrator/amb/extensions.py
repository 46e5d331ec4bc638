"""The AMB layer as engine :class:`~orchestrator.engine.run.Extensions`: our FMUs from the cache,
the ``levitated`` start, saturation and retainer-contact events, default divergence limits."""
from __future__ import annotations

from typing import Mapping

from ...fmus.build import carried_data
from ..engine.fmu import FmuInstance
from ..engine.run import Extensions
from .equilibrium import levitated_start
from .flag_events import FlagEvents
from .our_fmus import OurFmus


def rotor_limits(instances: Mapping[str, FmuInstance]) -> dict[str, float]:
    """Default limits of our rotors: |y_*|, |p_*| <= the machine's ``[limits] clearance_multiple``
    times the rotor's retainer clearance (none when either is absent or 0)."""
    out = {}
    for inst in instances.values():
        if inst.model_name != "AmbRotor":
            continue
        factor = carried_data(inst.path, "machine").get("limits", {}).get("clearance_multiple", 0.0)
        bound = factor * inst.get_value("retainer_clearance")
        if bound > 0:
            out.update({f"{inst.name}.y_*": bound, f"{inst.name}.p_*": bound})
    return out


def amb_extensions(fmi: int = 2, quiet: bool = True, native: bool = False) -> Extensions:
    """Extensions for runs of AMB systems with our FMUs built for FMI ``fmi`` (``native``: their native
    builds where they exist, as a run file's ``native = true`` asks)."""
    return Extensions(resolve=OurFmus(fmi, quiet, native), native_resolve=OurFmus(fmi, quiet, True), initializers={"levitated": levitated_start},
                      observers=lambda: [FlagEvents()], limits=rotor_limits)
