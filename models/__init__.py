"""Model data (numbers only): one folder per machine, shipped here or anywhere on the user's disk.

A machine folder holds ``machine.toml`` (its name, the data files by role, the start values of
our FMUs and the analysis settings), the data files it names (``rotor``, ``actuator``,
``controllers``, ``compensator``; TOML, SI units, the source of every number beside it), and
any systems (``.ssd``) and run files. This module only locates and reads them; nothing here
holds a machine's numbers.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from .machine_schema import ROLES, MachineDoc

DATA = Path(__file__).resolve().parent
#: the machine shipped with the package (Lantto 1999)
SHIPPED = DATA / "lantto"
MANIFEST = "machine.toml"
EXPERIMENT = "experiment.toml"  # the default experiment's run file, as our FMUs carry it


class MachineError(ValueError):
    """A machine folder that cannot be used (missing or malformed file); the message names it."""


def _read(f: Path) -> dict:
    try:
        with open(f, "rb") as fh:
            return tomllib.load(fh)
    except OSError as e:
        raise MachineError(f"{f}: cannot read ({e.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:  # TOML is UTF-8 text
        raise MachineError(f"{f}: malformed TOML ({e})") from None


@dataclass(frozen=True)
class Machine:
    """A machine folder: ``files`` maps each data role to its file; ``settings`` is machine.toml."""

    folder: Path
    name: str
    files: dict[str, Path]
    settings: dict

    def load(self, role: str) -> dict:
        """The data of one role (e.g. ``"rotor"``) as a plain dict."""
        if role not in self.files:
            raise MachineError(f"machine {self.name!r} ({self.folder}) has no {role} data ([data] in {MANIFEST})")
        return _read(self.files[role])

    def section(self, name: str) -> dict:
        """A table of machine.toml (``controller``, ``analysis``, ``balance``); empty if absent."""
        return dict(self.settings.get(name, {}))

    def hashed_files(self) -> list[tuple[str, Path]]:
        """(name inside an FMU, file) of everything our FMUs carry of this machine: machine.toml,
        the data files, the run file of the default experiment."""
        out = [(MANIFEST, self.folder / MANIFEST)] + [(f"{r}.toml", f) for r, f in sorted(self.files.items())]
        run = self.settings.get("fmus", {}).get("default_experiment")
        return out + ([(EXPERIMENT, self.folder / run)] if run else [])

    def default_experiment(self) -> tuple[float, float, float] | None:
        """(start time, stop time, step) [s] of the run file ``[fmus] default_experiment`` names,
        or None where it names none."""
        run = self.settings.get("fmus", {}).get("default_experiment")
        if not run:
            return None
        d = _read(self.folder / run)
        try:
            return float(d.get("start_time", 0.0)), float(d["stop_time"]), float(d["step"])
        except (KeyError, TypeError, ValueError):
            raise MachineError(
                f"{self.folder / MANIFEST}: [fmus] default_experiment = {run!r}: the run file needs numbers "
                "stop_time and step (and start_time, default 0)"
            ) from None


def machine(folder: Path | str, may_lack: tuple[str, ...] = ()) -> Machine:
    """Read the machine folder ``folder`` (it must hold machine.toml). Data files of the roles
    ``may_lack`` may be absent (left out of ``files``): a design command writes them."""
    folder = Path(folder).resolve()
    f = folder / MANIFEST
    if not f.is_file():
        raise MachineError(f"{folder} is not a machine folder (no {MANIFEST})")
    d = _read(f)
    try:
        doc = MachineDoc.model_validate(d)
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(
            str(p) if re.fullmatch(r"[A-Za-z0-9_-]+", str(p)) else json.dumps(str(p), ensure_ascii=False)
            for p in err["loc"]
        )
        known = f" (known: {', '.join(ROLES)})" if err["type"] == "extra_forbidden" and err["loc"][0] == "data" else ""
        raise MachineError(f"{f}: {where}: {err['msg'].lower()}{known}") from None
    files = {}
    for role, name in doc.data.model_dump(exclude_none=True).items():
        p = folder / name
        if not p.is_file():
            if role in may_lack:
                continue
            raise MachineError(f"{f}: [data] {role} = {name!r}: no such file in the machine folder")
        files[role] = p
    run = doc.fmus.default_experiment
    if run and not (folder / run).is_file():
        raise MachineError(f"{f}: [fmus] default_experiment = {run!r}: no such file in the machine folder")
    return Machine(folder, str(d.get("name", folder.name)), files, d)


def machine_of(file: Path | str) -> Machine | None:
    """The machine whose folder holds ``file`` (a system or run file), or None."""
    folder = Path(file).resolve().parent
    return machine(folder) if (folder / MANIFEST).is_file() else None


def load(machine_name: str, role: str) -> dict:
    """Data of a shipped machine, e.g. ``load("lantto", "rotor")``."""
    return machine(DATA / machine_name).load(role)
