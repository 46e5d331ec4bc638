"""The build step: our components written as FMUs into the per-user cache.

:mod:`.bundle` packs components, slaves and machine data into pythonfmu/pythonfmu3 FMUs (and keeps
the cache, the unit definitions and the modelDescription completion); :mod:`.native_fmu` is the C
frame of the native FMUs, :mod:`.native_machine` and :mod:`.native_controller` generate their model
files, :mod:`.export_controller` writes any linear controller as an FMU, and :mod:`.builder` picks
the right one of these for each FMU of a machine (``amb-cosim build``).
"""
