"""The tuned design as files: the machine's ``controllers.toml`` with the tuned design added (a
file to put in the machine folder), the machine's own controller FMU built with it (the same
slave, discretization and levitated start as the starting design's, so the co-simulations
compare the designs and nothing else), and the base run with that FMU swapped in and the tuned
design selected."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import tomli_w

from ...fmus.packaging.builder import build
from ...models import machine_of
from ..engine.config.runfile import read_run, read_toml
from ..engine.errors import UserError


def write_designs(system: Path, table: dict, name: str, path: Path, comment: str) -> Path:
    """``path``: the machine's controllers file (the machine of ``system``) with the table
    ``[name]`` appended under ``comment``."""
    machine = machine_of(system)
    if machine is None or "controllers" not in machine.files:
        raise UserError(f"{system}: not in a machine folder with controllers; the tuned design needs one")
    own = machine.files["controllers"]
    if name in read_toml(own, "controllers"):
        raise UserError(f"the machine's {own.name} has a design {name!r} already: give the tuned one another name")
    head = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines())
    path.write_text(own.read_text().rstrip() + "\n\n" + head + design_toml(name, table))
    return path


def _value(v) -> str:
    """A TOML value (an inline table for a dict)."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    return tomli_w.dumps({"v": v})[4:].strip()


def design_toml(name: str, table: dict) -> str:
    """The table ``[name]`` as ``controllers.toml`` writes designs: a factor list one inline
    table per line."""
    lines = [f"[{name}]"]
    for k, v in table.items():
        if isinstance(v, list) and v and all(isinstance(f, dict) for f in v):
            lines += [f"{k} = ["] + [f"  {_value(f)}," for f in v] + ["]"]
        else:
            lines.append(f"{k} = {_value(v)}")
    return "\n".join(lines) + "\n"


def write_fmu(system: Path, designs: Path, folder: Path, native: bool) -> Path:
    """The machine's controller FMU (AmbController) carrying ``designs``, built into ``folder``."""
    machine = machine_of(system)
    assert machine is not None  # (write_designs checked)
    variant = dataclasses.replace(machine, files={**machine.files, "controllers": designs})
    return build(variant, folder, only=["AmbController"], native=native)["AmbController"]


def write_run(base: Path, controller: str, fmu: Path, name: str, path: Path) -> Path:
    """The base run file with ``controller``'s FMU swapped for ``fmu`` and the design ``name``
    selected, the system and inputs where the base run finds them."""
    doc = read_toml(base, "run")
    doc["system"] = str(read_run(base).system)
    for inp in doc.get("inputs", []):
        inp["file"] = str((base.parent / inp["file"]).resolve())
    doc.setdefault("parameters", {}).setdefault(controller, {})["design"] = name
    doc["swap"] = {**doc.get("swap", {}), controller: str(fmu.resolve().relative_to(path.parent.resolve()))}
    if "file" in doc.get("output", {}):
        doc["output"]["file"] = f"{path.stem}.mcap"
    doc["description"] = f"{doc.get('description', base.stem)}; the tuned controller {name}"
    path.write_text(tomli_w.dumps(doc))
    return path
