"""Our FMUs for the engine: the resolver that finds (and builds when needed) the FMUs of a
machine in the per-user cache, for systems whose component sources are not files.

A component whose ``source`` is ``resources/<one of our model identifiers>.fmu`` (the .ssp layout,
e.g. ``resources/AmbRotor.fmu``) and does not exist as a file is built for the machine folder that holds the system (its
``machine.toml``). Only the FMUs a system uses are built.
"""

from __future__ import annotations

from pathlib import Path

from ....fmus.packaging.builder import ensure
from ....fmus.packaging.bundle import FMUS, NATIVE
from ....models import MachineError, machine_of
from ...engine.errors import UserError
from ...engine.load.ssp import SystemStructure


class OurFmus:
    """Resolver (see :data:`orchestrator.engine.system.Resolver`) for FMI ``fmi`` builds; with
    ``native``, the native (C) build of the FMUs that have one (``fmus.packaging.bundle.NATIVE``)."""

    def __init__(self, fmi: int = 2, quiet: bool = True, native: bool = False):
        self.fmi, self.quiet, self.native = fmi, quiet, native

    def __call__(self, structure: SystemStructure, name: str, path: Path) -> Path | None:
        ident = path.stem
        if ident not in FMUS or path != (structure.file.parent / "resources" / f"{ident}.fmu").resolve():
            return None  # not our naming rule: a missing file stays an error
        try:
            m = machine_of(structure.file)
        except MachineError as e:
            raise UserError(str(e)) from None
        if m is None:
            raise UserError(
                f"component {name!r}: {path} does not exist, and {structure.file.parent} is not a machine "
                f"folder (no machine.toml) to build {ident} for"
            )
        try:
            native = self.native and ident in NATIVE
            return ensure(m, [ident], fmi=2 if native else self.fmi, quiet=self.quiet, native=native)[ident]
        except (ValueError, MachineError) as e:
            raise UserError(f"component {name!r}: cannot build {ident} for machine {m.name!r}: {e}") from None
