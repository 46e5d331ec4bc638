"""The AMB layer as engine :class:`~orchestrator.engine.run.Extensions`: our FMUs from the cache,
the ``levitated`` start, saturation and retainer-contact events."""
from __future__ import annotations

from ..engine.run import Extensions
from .equilibrium import levitated_start
from .flag_events import FlagEvents
from .our_fmus import OurFmus


def amb_extensions(fmi: int = 2, quiet: bool = True) -> Extensions:
    """Extensions for runs of AMB systems with our FMUs built for FMI ``fmi``."""
    return Extensions(resolve=OurFmus(fmi, quiet), initializers={"levitated": levitated_start},
                      observers=lambda: [FlagEvents()])
