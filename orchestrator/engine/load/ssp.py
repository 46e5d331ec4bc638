"""Read an SSP 1.0 system structure description (``.ssd``, or an ``.ssp`` archive) into dataclasses.

Supported: one ``ssd:System`` with ``ssd:Component`` elements (``source`` relative to the
.ssd; whether it lies in the .ssd's folder is kept), their ``ssd:Connectors`` (kind
input/output/parameter, optional ``ssc:Real unit``), ``ssd:ParameterBindings`` with
``ssv:Real/Integer/Boolean/String`` values, inline or in an ``.ssv`` file (``source``), and ``ssd:Connections`` between component connectors. An ``.ssp``
is unpacked into a temporary folder (removed at exit) and its ``SystemStructure.ssd`` read.
"""

from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from .archives import check_archive
from .scratch import scratch

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}

CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter", "structuralParameter", "inout")


@dataclass
class Component:
    name: str
    source: str  # as written in the .ssd
    path: Path  # resolved against the .ssd folder
    inside: bool = True  # path (symbolic links followed) lies in the .ssd's folder or below it
    connectors: dict[str, tuple[str, str]] = field(default_factory=dict)  # name -> (kind, unit)
    parameters: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class SystemStructure:
    name: str
    file: Path
    components: dict[str, Component]
    connections: list[Connection]


def _boolean(s: str) -> bool:
    if s.strip() not in ("true", "false", "1", "0"):
        raise ValueError(s)
    return s.strip() in ("true", "1")


def _real(s: str) -> float:
    x = float(s)
    if not math.isfinite(x):
        raise ValueError(s)
    return x


def _value(el: ET.Element, where: str) -> object:
    """The value of an ``ssv:Parameter`` (xs:double, xs:int, xs:boolean or text)."""
    for tag, conv, what in (
        ("Real", _real, "a finite number"),
        ("Integer", int, "an integer"),
        ("Boolean", _boolean, "true or false"),
        ("String", str, "text"),
    ):
        v = el.find(f"ssv:{tag}", NS)
        if v is not None:
            text = v.get("value")
            if text is None:
                raise UserError(f"{where}: parameter {el.get('name')!r}: ssv:{tag} has no value attribute")
            try:
                return conv(text)
            except ValueError:
                raise UserError(
                    f"{where}: parameter {el.get('name')!r}: ssv:{tag} value must be {what}, got {text!r}"
                ) from None
    raise UserError(f"{where}: parameter {el.get('name')!r}: no ssv:Real/Integer/Boolean/String value")


def _named(el: ET.Element, attrs: tuple[str, ...], what: str, where: str) -> list[str]:
    """The values of the required attributes ``attrs`` of ``el``."""
    vals = [el.get(a) or "" for a in attrs]
    if not all(vals):
        missing = [a for a, v in zip(attrs, vals) if not v]
        raise UserError(f"{where}: {what} without {' and '.join(missing)}")
    return vals


def _unpack(ssp: Path) -> Path:
    """The SystemStructure.ssd of ``ssp``, unpacked into this process's scratch folder (removed at exit)."""
    try:
        with zipfile.ZipFile(ssp) as z:
            check_archive(ssp, "SSP archive")
            if "SystemStructure.ssd" not in z.namelist():
                raise UserError(f"{ssp}: no SystemStructure.ssd in the archive")
            d = Path(tempfile.mkdtemp(prefix="ssp-", dir=scratch()))
            z.extractall(d)
    except zipfile.BadZipFile:
        raise UserError(f"{ssp}: not an SSP (zip) archive") from None
    return d / "SystemStructure.ssd"


def _parse(file: Path, what: str) -> ET.Element:
    try:
        return ET.parse(file).getroot()
    except ET.ParseError as e:
        raise UserError(f"{file}: not well-formed XML ({e})") from None
    except OSError as e:
        raise UserError(f"{what} {file}: {e.strerror}") from None


def read_ssd(file: Path | str) -> SystemStructure:
    """Parse ``file`` (.ssd or .ssp); raises :class:`UserError` with the file name on malformed input."""
    file = Path(file)
    if not file.is_file():
        raise UserError(f"system file not found: {file}")
    given = file
    if file.suffix.lower() == ".ssp":
        file = _unpack(file)
    root = _parse(file, "system file")
    system = root.find("ssd:System", NS)
    if system is None:
        raise UserError(f"{file}: no ssd:System element (is this an SSP 1.0 .ssd?)")
    comps: dict[str, Component] = {}
    for c in system.iterfind("ssd:Elements/ssd:Component", NS):
        comp = _component(c, file)
        if comp.name in comps:
            raise UserError(f"{file}: two components named {comp.name!r}")
        comps[comp.name] = comp
    conns = []
    for k in system.iterfind("ssd:Connections/ssd:Connection", NS):
        conn = Connection(
            *_named(k, ("startElement", "startConnector", "endElement", "endConnector"), "a connection", str(file))
        )
        for el in (conn.start_element, conn.end_element):
            if el not in comps:
                raise UserError(
                    f"{file}: connection {conn}: no component named {el!r} (components: {', '.join(comps)})"
                )
        conns.append(conn)
    return SystemStructure(name=system.get("name") or given.stem, file=given, components=comps, connections=conns)


def _component(c: ET.Element, file: Path) -> Component:
    """One ``ssd:Component`` of ``file``: its source, connectors and parameter bindings."""
    name, source = c.get("name"), c.get("source")
    if not name or not source:
        raise UserError(f"{file}: a component needs both name and source")
    path, folder = (file.parent / source).resolve(), file.parent.resolve()
    comp = Component(name=name, source=source, path=path, inside=path.is_relative_to(folder))
    for k in c.iterfind("ssd:Connectors/ssd:Connector", NS):
        cname, kind = _named(k, ("name", "kind"), f"a connector of {name!r}", str(file))
        if kind not in CONNECTOR_KINDS:
            raise UserError(
                f"{file}: connector {name}.{cname}: kind {kind!r} is not one of {', '.join(CONNECTOR_KINDS)}"
            )
        real = k.find("ssc:Real", NS)
        comp.connectors[cname] = (kind, (real.get("unit") if real is not None else None) or "")
    for b in c.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if b.get("source"):
            ssv = file.parent / str(b.get("source"))
            sets, where = [_parse(ssv, f"component {name!r}: parameter file")], str(ssv)
        else:
            sets, where = b.findall("ssd:ParameterValues/ssv:ParameterSet", NS), str(file)
        for ps in sets:
            for p in ps.iterfind("ssv:Parameters/ssv:Parameter", NS):
                (pname,) = _named(p, ("name",), f"a parameter of {name!r}", where)
                comp.parameters[pname] = _value(p, where)
    return comp
