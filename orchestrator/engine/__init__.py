"""The generic co-simulation engine: SSP loading, FMU instances, coupling algorithms, run events
(manipulators), observers (recorders, progress) and the run of a run file.

It knows no machine and no FMU by name: it imports nothing from ``components``, ``fmus``,
``models`` or the AMB layer (``orchestrator.amb``); an application adds what it needs through
:class:`.run.Extensions` (where its own FMUs come from, named start initializers, observers).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("amb-cosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
