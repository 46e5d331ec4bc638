"""Small SSP systems written by the tests: components of any FMUs and their connections."""

from pathlib import Path

SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssd:System name="{name}"><ssd:Elements>
"""


def small_system(tmp_path, name, components: dict, connections=(), params: dict | None = None):
    """Write ``name``.ssd with components {name: fmu path} and connections (a.x, b.y)."""
    body = ""
    for c, f in components.items():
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
