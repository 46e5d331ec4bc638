"""A shaft drawing as data: material, sections, disks, stations (a shaft TOML file as a dict).

::

    [material]           # default for every section; a section may override E, G or nu, rho
    E = 2.11e11          # [Pa]
    nu = 0.3             # [-] (or G [Pa])
    rho = 7810.0         # [kg/m^3]
    damping_ratio = 0.002  # [-] optional: modal damping of every bending mode (0 = none)
    [[section]]          # in order from the 1-end; n elements of equal length
    length = 0.10        # [m]
    outer_diameter = 0.08
    inner_diameter = 0.0
    n = 2
    [[disk]]             # a rigid disk (or, with only a mass, an added point mass)
    node = 3             # node index: 0 = the 1-end face, one node between each two elements
    mass = 12.0          # [kg]
    polar_inertia = 0.08       # [kg m^2] about the shaft axis
    transverse_inertia = 0.045 # [kg m^2] about a diameter through the disk's centre of mass
    offset = 0.0         # [m] the disk's centre of mass along the axis from its node (+ towards the 2-end)
    [[station]]          # what the AMB loop sees
    kind = "bearing"     # bearing | sensor | unbalance
    name = "1"
    node = 2
    [retainer]           # optional: copied into the rotor data
    clearance = 250e-6   # [m]
    radius = 0.03        # [m]

Units SI. Exactly two bearings and two sensors (the rotor FMU's ends 1 and 2, in file order),
any number of unbalance (balancing) planes. Every problem raises ``ValueError`` naming the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .beam import Element

KINDS = ("bearing", "sensor", "unbalance")


@dataclass(frozen=True)
class Disk:
    """A rigid disk at a node (with only a mass: an added point mass)."""

    node: int
    mass: float  # [kg]
    polar_inertia: float = 0.0  # [kg m^2]
    transverse_inertia: float = 0.0  # [kg m^2] about its own centre of mass
    offset: float = 0.0  # [m] along the axis from the node


@dataclass(frozen=True)
class Station:
    """Where the AMB loop meets the rotor: a bearing (its force), a sensor (its reading) or a
    balancing plane (its unbalance), at a node."""

    kind: str  # bearing | sensor | unbalance
    name: str
    node: int


@dataclass(frozen=True)
class Shaft:
    """Elements in order from the 1-end, the nodes' axial positions, disks and stations."""

    elements: list[Element]
    disks: list[Disk] = field(default_factory=list)
    stations: list[Station] = field(default_factory=list)
    damping_ratio: float = 0.0
    retainer: dict = field(default_factory=dict)
    outer_diameters: list[float] = field(default_factory=list)  # per element, for drawing

    @property
    def nodes(self) -> np.ndarray:
        """Axial position of each node [m], 0 at the 1-end."""
        return np.concatenate([[0.0], np.cumsum([e.length for e in self.elements])])

    def stations_of(self, kind: str) -> list[Station]:
        return [s for s in self.stations if s.kind == kind]

    # ---- rigid-body properties, summed over the pieces in closed form --------------------------
    def mass(self) -> float:
        """Total mass [kg]."""
        return sum(e.rho * e.area * e.length for e in self.elements) + sum(d.mass for d in self.disks)

    def centre_of_mass(self) -> float:
        """Axial position of the centre of mass [m] from the 1-end."""
        z = self.nodes
        s = sum(e.rho * e.area * e.length * (z[k] + e.length / 2) for k, e in enumerate(self.elements))
        s += sum(d.mass * (z[d.node] + d.offset) for d in self.disks)
        return s / self.mass()

    def polar_inertia(self) -> float:
        """Moment of inertia about the shaft axis [kg m^2]."""
        return sum(e.rho * 2 * e.inertia * e.length for e in self.elements) + sum(d.polar_inertia for d in self.disks)

    def transverse_inertia(self) -> float:
        """Moment of inertia about a diameter through the centre of mass [kg m^2]."""
        z, zc = self.nodes, self.centre_of_mass()
        out = 0.0
        for k, e in enumerate(self.elements):
            m, L, mid = e.rho * e.area * e.length, e.length, z[k] + e.length / 2
            out += m * L * L / 12 + m * (mid - zc) ** 2 + e.rho * e.inertia * L  # tube: rho I L about its own diameter
        for d in self.disks:
            out += d.transverse_inertia + d.mass * (z[d.node] + d.offset - zc) ** 2
        return out


def _number(d: dict, key: str, where: str, positive: bool = True, default=None) -> float:
    if key not in d:
        if default is not None:
            return float(default)
        raise ValueError(f"{where}: missing {key}")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where}.{key}: must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise ValueError(f"{where}.{key}: must be positive, got {v!r}")
    if not positive and v < 0:
        raise ValueError(f"{where}.{key}: must be >= 0, got {v!r}")
    return float(v)


def _material(base: dict, over: dict, where: str) -> tuple[float, float, float]:
    """(E, G, rho) of a section: the [material] table with the section's overrides."""
    d = {**base, **{k: over[k] for k in ("E", "G", "nu", "rho") if k in over}}
    if "G" in over and "nu" not in over:
        d.pop("nu", None)
    if "nu" in over and "G" not in over:
        d.pop("G", None)
    E = _number(d, "E", where)
    rho = _number(d, "rho", where)
    if "G" in d and "nu" in d:
        raise ValueError(f"{where}: give nu or G, not both")
    if "G" in d:
        G = _number(d, "G", where)
    else:
        nu = _number(d, "nu", where, positive=False)
        if not nu < 0.5:
            raise ValueError(f"{where}.nu: must be below 0.5, got {nu!r}")
        G = E / (2.0 * (1.0 + nu))
    return E, G, rho


def shaft_from_dict(d: dict, source: str = "shaft") -> Shaft:
    """Check and build a :class:`Shaft` from a shaft file's dict."""
    known = {"material", "section", "disk", "station", "retainer", "name", "description"}
    extra = set(d) - known
    if extra:
        raise ValueError(f"{source}: unknown key(s) {', '.join(sorted(extra))} (known: {', '.join(sorted(known))})")
    mat = d.get("material", {})
    if not isinstance(mat, dict):
        raise ValueError(f"{source}: [material] must be a table")
    zeta = _number(mat, "damping_ratio", f"{source}.material", positive=False, default=0.0)
    base = {k: v for k, v in mat.items() if k != "damping_ratio"}
    elements, diameters = _sections(d.get("section"), base, source)
    n_nodes = len(elements) + 1
    disks = [_disk(x, f"{source}.disk[{k}]", n_nodes) for k, x in enumerate(d.get("disk", []))]
    stations = _stations(d.get("station", []), source, n_nodes)
    retainer = d.get("retainer", {})
    if not isinstance(retainer, dict) or set(retainer) - {"clearance", "radius"}:
        raise ValueError(f"{source}: [retainer] takes clearance and radius [m]")
    ret = {k: _number(retainer, k, f"{source}.retainer") for k in retainer}
    return Shaft(elements, disks, stations, zeta, ret, diameters)


def _sections(sections, base: dict, source: str) -> tuple[list[Element], list[float]]:
    """The elements of the ``[[section]]`` tables (each split into ``n``) and their outer diameters [m]."""
    if not isinstance(sections, list) or not sections:
        raise ValueError(f"{source}: no [[section]] (the shaft needs at least one)")
    elements, diameters = [], []
    for k, s in enumerate(sections):
        where = f"{source}.section[{k}]"
        unknown = set(s) - {"length", "outer_diameter", "inner_diameter", "n", "E", "G", "nu", "rho"}
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
        L = _number(s, "length", where)
        do = _number(s, "outer_diameter", where)
        di = _number(s, "inner_diameter", where, positive=False, default=0.0)
        if not di < do:
            raise ValueError(f"{where}: inner_diameter {di} must be below outer_diameter {do}")
        n = s.get("n", 1)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{where}.n: must be a positive integer, got {n!r}")
        E, G, rho = _material(base, s, where)
        elements += [Element(L / n, do, di, E, G, rho)] * n
        diameters += [do] * n
    return elements, diameters


def _node_of(item: dict, where: str, n_nodes: int) -> int:
    v = item.get("node")
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n_nodes:
        raise ValueError(f"{where}.node: must be a node index 0..{n_nodes - 1}, got {v!r}")
    return v


def _disk(x: dict, where: str, n_nodes: int) -> Disk:
    """One ``[[disk]]`` table."""
    unknown = set(x) - {"node", "mass", "polar_inertia", "transverse_inertia", "offset"}
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    off = x.get("offset", 0.0)
    if isinstance(off, bool) or not isinstance(off, (int, float)) or not math.isfinite(off):
        raise ValueError(f"{where}.offset: must be a finite number, got {off!r}")
    return Disk(
        _node_of(x, where, n_nodes),
        _number(x, "mass", where),
        _number(x, "polar_inertia", where, positive=False, default=0.0),
        _number(x, "transverse_inertia", where, positive=False, default=0.0),
        float(off),
    )


def _stations(items: list, source: str, n_nodes: int) -> list[Station]:
    """The ``[[station]]`` tables: two bearings and two sensors (ends 1 and 2, in file order), names unique per kind."""
    stations = []
    for k, x in enumerate(items):
        where = f"{source}.station[{k}]"
        if x.get("kind") not in KINDS:
            raise ValueError(f"{where}.kind: must be one of {', '.join(KINDS)}, got {x.get('kind')!r}")
        name = x.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}.name: must be a non-empty string")
        stations.append(Station(x["kind"], name, _node_of(x, where, n_nodes)))
    for kind in ("bearing", "sensor"):
        got = [s for s in stations if s.kind == kind]
        if len(got) != 2:
            raise ValueError(
                f"{source}: {len(got)} {kind} station(s); the rotor needs two (ends 1 and 2, in file order)"
            )
    names = [(s.kind, s.name) for s in stations]
    if len(set(names)) != len(names):
        raise ValueError(f"{source}: a station name is given twice for the same kind")
    return stations
