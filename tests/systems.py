"""Small SSP systems written by the tests: components of any FMUs and their connections."""

import shutil
from pathlib import Path

SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}"><ssd:Elements>
"""


def small_system(tmp_path, name, components: dict, connections=(), params: dict | None = None):
    """Write ``name``.ssd with components {name: fmu path} and connections (a.x, b.y). An FMU
    outside ``tmp_path`` is copied into ``tmp_path/fmus/<component>/`` first: a system names only
    FMUs in its own folder (as a user's does)."""
    body = ""
    for c, f in components.items():
        f = inside(Path(f), Path(tmp_path), c)
        bind = ""
        for p, v in (params or {}).get(c, {}).items():
            tag = {str: "String", float: "Real", int: "Integer", bool: "Boolean"}[type(v)]
            val = str(v).lower() if isinstance(v, bool) else v
            bind += f'<ssv:Parameter name="{p}"><ssv:{tag} value="{val}"/></ssv:Parameter>'
        if bind:
            bind = (
                f'<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" '
                f'name="p"><ssv:Parameters>{bind}</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues>'
                f"</ssd:ParameterBinding></ssd:ParameterBindings>"
            )
            body += f'    <ssd:Component name="{c}" source="{Path(f).as_posix()}">{bind}</ssd:Component>\n'
        else:
            body += f'    <ssd:Component name="{c}" source="{Path(f).as_posix()}"/>\n'
    conns = "".join(
        f'<ssd:Connection startElement="{a.split(".")[0]}" startConnector="{a.split(".", 1)[1]}" '
        f'endElement="{b.split(".")[0]}" endConnector="{b.split(".", 1)[1]}"/>'
        for a, b in connections
    )
    p = tmp_path / f"{name}.ssd"
    p.write_text(
        SSD_HEAD.format(name=name) + body + f"</ssd:Elements><ssd:Connections>{conns}</ssd:Connections>"
        "</ssd:System></ssd:SystemStructureDescription>"
    )
    return p


def inside(fmu: Path, folder: Path, component: str) -> Path:
    """``fmu``, or its copy in ``folder/fmus/<component>/`` when it lies outside ``folder``;
    the path relative to ``folder``."""
    if fmu.resolve().is_relative_to(folder.resolve()):
        return fmu.resolve().relative_to(folder.resolve())
    dest = folder / "fmus" / component / fmu.name
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(fmu, dest)
    return dest.relative_to(folder)
