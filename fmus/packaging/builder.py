"""Build the FMUs of a machine: the pythonfmu builds of :mod:`.bundle`, the native C builds of
:mod:`.native_machine`, and the design-file controllers of :mod:`.export_controller`, into the
folder (:func:`build`; the default folder is the machine's in the per-user cache, which the
orchestrator keeps private and verified: ``orchestrator/amb/runtime/our_fmus.py``).

This module sits above the three builders, so none of them imports another's dispatcher.
"""

from __future__ import annotations

from pathlib import Path

from ...models import Machine
from .bundle import FMUS, NATIVE, available, build_fmu, bundle_name, cache_dir, machine_sources
from .export_controller import export_design_file
from .native_machine import write_native_machine_fmu


def build(
    machine: Machine,
    dest: Path | str | None = None,
    only: list[str] | None = None,
    quiet: bool = True,
    fmi: int = 2,
    native: bool = False,
) -> dict[str, Path]:
    """Build the FMUs of ``machine`` (FMI 2.0 with pythonfmu, or 3.0 with pythonfmu3; ``native``:
    the C builds of :data:`NATIVE`, of the same FMI version) into ``dest`` (default: the cache).
    ``only``: model identifiers (default: all the machine has data for).

    Returns {model identifier: .fmu path}. Each FMU is written to a temporary name first and
    moved into place, so a concurrent reader never sees half an FMU.
    """
    if fmi not in (2, 3):
        raise ValueError(f"FMI version must be 2 or 3, got {fmi!r}")
    idents = available(machine, native) if only is None else list(only)
    if native and not idents:
        raise ValueError(f"machine {machine.name!r} has none of the FMUs with a native build ({', '.join(NATIVE)})")
    for ident in idents:
        if ident not in FMUS:
            raise ValueError(f"unknown FMU {ident!r} (ours: {', '.join(FMUS)})")
        if native and ident not in NATIVE:
            raise ValueError(f"{ident} has no native build yet (native: {', '.join(NATIVE)})")
        if FMUS[ident][2] not in machine.files:
            raise ValueError(f"machine {machine.name!r} has no {FMUS[ident][2]} data for {ident}")
    dest = Path(dest) if dest is not None else cache_dir(machine, fmi, native)
    dest.mkdir(parents=True, exist_ok=True)
    built = {}
    for ident in idents:
        module, cls, role = FMUS[ident]
        if role == "design":
            built[ident] = export_design_file(
                machine.files["design"], dest / f"{ident}.fmu", fmi=fmi, name=ident, native=native
            )
            continue
        if native:
            built[ident] = write_native_machine_fmu(ident, machine, dest / f"{ident}.fmu", fmi)
        else:
            built[ident] = build_fmu(
                ident,
                module,
                cls,
                machine_sources(machine),
                bundle_name(ident, machine, fmi),
                dest / f"{ident}.fmu",
                fmi,
                machine.default_experiment(),
            )
        if not quiet:
            print(f"built {built[ident]}")
    return built
