"""Our FMUs for the engine: the FMU cache (:func:`ensure`), and the resolver that finds (and
builds when needed) the FMUs of a machine in it, for systems whose component sources are not files.

The cache (``$AMB_COSIM_FMU_DIR``, else the per-user cache folder) must be private to the user
(:func:`~..engine.load.cache.private_folder`), and every FMU in it is used only while it has the
SHA-256 stored beside it when it was built; a damaged, replaced or unsealed FMU is built anew.

A component whose ``source`` is ``resources/<one of our model identifiers>.fmu`` (the .ssp layout,
e.g. ``resources/AmbRotor.fmu``) and does not exist as a file is built for the machine folder that holds the system (its
``machine.toml``). Only the FMUs a system uses are built.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from ....fmus.packaging.bundle import FMUS, NATIVE, available, cache_dir, cache_root
from ....models import Machine, MachineError, machine_of
from ...engine.errors import UserError
from ...engine.load.cache import cached, private_folder
from ...engine.load.ssp import SystemStructure


def ensure(
    machine: Machine, only: list[str] | None = None, fmi: int = 2, quiet: bool = True, native: bool = False
) -> dict[str, Path]:
    """The cached FMUs ``only`` (default: all the machine has data for), built where missing or
    not verified; {model identifier: path}. Raises :class:`UserError` for a cache that is not private."""
    private_folder(cache_root(), "FMU cache")
    d = cache_dir(machine, fmi, native)
    want = available(machine, native) if only is None else list(only)
    if native and not want:
        raise ValueError(f"machine {machine.name!r} has none of the FMUs with a native build ({', '.join(NATIVE)})")
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    kind = f"native, FMI {fmi}.0" if native else f"FMI {fmi}.0"
    for ident in want:

        def make(tmp: Path, ident: str = ident) -> None:
            if not quiet:
                print(f"building {ident} ({kind}, machine {machine.name}) into {d} ...", file=sys.stderr, flush=True)
            from ....fmus.packaging.builder import build  # (scipy and the build tools: only to build)

            with tempfile.TemporaryDirectory(dir=d) as folder:
                os.replace(build(machine, folder, only=[ident], fmi=fmi, native=native)[ident], tmp)

        out[ident] = cached(d / f"{ident}.fmu", make)
    return out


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
            return ensure(m, [ident], fmi=self.fmi, quiet=self.quiet, native=native)[ident]
        except (ValueError, MachineError) as e:
            raise UserError(f"component {name!r}: cannot build {ident} for machine {m.name!r}: {e}") from None
