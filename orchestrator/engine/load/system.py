"""A loaded system: FMU instances, checked connections, and the evaluation order.

The order comes from direct feedthrough (modelDescription ModelStructure/Outputs
dependencies; an output without declared dependencies is assumed to depend on every input):
an instance whose outputs depend on an input is evaluated after the instance feeding that
input. A cycle of such dependencies is an algebraic loop: reported with its members and
links, or (``allow_loops``) kept in ``System.loops`` for the master to iterate.
The engine knows no FMU by name: an application's own FMUs (source not a file) are found by
the ``resolve`` callback it passes.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import dataclass
from graphlib import TopologicalSorter
from pathlib import Path

from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..errors import UserError
from ..work_limits import FMU_VARIABLES
from .fmu import FmuInstance, accepts
from .ssp import Connection, SystemStructure
from .units import conversion


@dataclass(frozen=True)
class Link:
    """A checked connection: source output -> destination input."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    scale: tuple[float, float] | None = None  # unit conversion: dst = a * src + b


#: where a component's FMU is when its ``source`` is not a file (an application's own FMUs):
#: called with (system structure, component name, resolved source path); None = not ours
Resolver = Callable[[SystemStructure, str, Path], "Path | None"]


class System:
    """Instantiated FMUs of an SSP system, with parameters applied and links checked.

    ``swap`` replaces instances' FMUs; a swapped-in FMU's bindings to parameters it does not
    have are dropped with one warning in ``self.warnings`` (``strict``: an error). ``resolve``
    finds FMUs whose source is not a file (see :data:`Resolver`). A source outside the
    structure's folder (absolute, ``../``, or a symbolic link leading out) is refused unless
    ``external_fmus``: a system received from elsewhere must not run an FMU that happens to lie
    elsewhere on this machine. Swapped-in FMUs are named by the caller and always allowed.
    ``reuse``: each FMU is unpacked once per process and its folder kept for the next system
    that loads it (see :class:`FmuInstance`).
    """

    def __init__(
        self,
        structure: SystemStructure,
        resolve: Resolver | None = None,
        swap: dict[str, Path] | None = None,
        allow_loops: bool = False,
        strict: bool = False,
        max_variables: int = FMU_VARIABLES,
        external_fmus: bool = False,
        reuse: bool = False,
    ):
        self.structure = structure
        self.allow_loops = allow_loops
        self.strict = strict
        self.swapped = set(swap or {})
        self.warnings: list[str] = []
        self.instances: dict[str, FmuInstance] = {}
        for name in swap or {}:
            if name not in structure.components:
                close = difflib.get_close_matches(name, structure.components, n=1, cutoff=0.5)
                hint = f"; did you mean {close[0]}?" if close else ""
                raise UserError(
                    f"swap: no instance named {name!r}{hint} (instances: {', '.join(structure.components)})"
                )
        try:
            for name, comp in structure.components.items():
                if name in self.swapped:
                    path = Path((swap or {})[name])
                elif not comp.path.is_file() and resolve is not None:
                    path = resolve(structure, name, comp.path) or comp.path
                else:
                    path = comp.path
                if path == comp.path and not comp.inside and not external_fmus:
                    home = structure.file
                    where = f"the archive {home}" if home.suffix.lower() == ".ssp" else f"the folder of {home}"
                    raise UserError(
                        f"component {name!r}: source {comp.source!r} lies outside {where}; move the FMU "
                        "there, or allow FMUs from elsewhere with --allow-external-fmus (Python: external_fmus=True)"
                    )
                self.instances[name] = FmuInstance(name, path, max_variables, reuse)
            self.links = [self._check(c) for c in structure.connections]
            self._check_parameters()
            self.order = self._order()
        except BaseException:
            self.close()
            raise

    def _check(self, c: Connection) -> Link:
        src, dst = self.instances[c.start_element], self.instances[c.end_element]
        sv, dv = src.var(c.start_connector), dst.var(c.end_connector)
        if sv.causality != "output":
            raise UserError(f"connection {c}: {c.start_element}.{sv.name} is an {sv.causality}, not an output")
        if dv.causality != "input":
            raise UserError(f"connection {c}: {c.end_element}.{dv.name} is an {dv.causality}, not an input")
        for inst, v in ((c.start_element, sv), (c.end_element, dv)):
            if v.kind not in ("real", "integer", "boolean", "string"):
                raise UserError(
                    f"connection {c}: {inst}.{v.name} is a {v.type}; connections of that type are not supported"
                )
        if sv.kind != dv.kind:
            raise UserError(
                f"connection {c}: type {sv.type} of {c.start_element}.{sv.name} does not match "
                f"{dv.type} of {c.end_element}.{dv.name}"
            )
        scale = None
        if sv.kind == "real":
            scale = conversion(
                sv, dv, f"{c} ({c.start_element}.{sv.name} [{sv.unit}] -> {c.end_element}.{dv.name} [{dv.unit}])"
            )
        return Link(c.start_element, sv.name, c.end_element, dv.name, scale)

    def _check_parameters(self) -> None:
        dropped = []
        for name, comp in self.structure.components.items():
            inst = self.instances[name]
            for p in comp.parameters:
                if p not in inst.variables and name in self.swapped and not self.strict:
                    dropped.append(f"{name}.{p}")
                    continue
                v = inst.var(p)
                if v.causality not in ("parameter", "input"):
                    raise UserError(
                        f"component {name!r}: {p} is an {v.causality}; only parameters and inputs can be bound"
                    )
                value = comp.parameters[p]
                if not accepts(v.kind, value):
                    raise UserError(f"component {name!r}: binding {p} = {value!r} does not fit its type {v.type}")
        if dropped:
            self.warnings.append(f"bindings the swapped-in FMU does not have, dropped: {', '.join(dropped)}")

    def _order(self) -> list[str]:
        """Instances sorted so that feedthrough sources come first; sets ``self.loops``.

        The strongly connected components of the feedthrough graph (scipy.sparse.csgraph) are
        put in dependency order (graphlib); a component of more than one instance, or an
        instance feeding itself through feedthrough, is an algebraic loop. ``self.loops`` lists
        them (members in declaration order); unless ``allow_loops``, the first is an error.
        """
        deps, via = self._feedthrough()
        comps = _components_in_order(list(self.instances), deps)
        self.loops = [c for c in comps if len(c) > 1 or c[0] in deps[c[0]]]
        if self.loops and not self.allow_loops:
            c = self.loops[0]
            links = [x for a in c for b in c for x in via.get((a, b), [])]
            raise UserError(
                f"algebraic loop (direct feedthrough around a cycle) through {', '.join(c)}: "
                f'{"; ".join(links)}. Set algebraic_loops = "iterate" in the run file to solve it by '
                f'fixed-point iteration at every communication point, use coupling = "jacobi" '
                f"(one step of delay per link), or break it with a component without direct feedthrough"
            )
        return [n for c in comps for n in c]

    def _feedthrough(self) -> tuple[dict[str, set[str]], dict[tuple[str, str], list[str]]]:
        """({instance: the instances feeding it through direct feedthrough}, {(source,
        destination): the links that do, as text})."""
        deps: dict[str, set[str]] = {n: set() for n in self.instances}
        via: dict[tuple[str, str], list[str]] = {}
        for lk in self.links:
            ft = self.instances[lk.dst].feedthrough
            if any(d is None or lk.dst_var in d for d in ft.values()):
                deps[lk.dst].add(lk.src)
                via.setdefault((lk.src, lk.dst), []).append(f"{lk.src}.{lk.src_var} -> {lk.dst}.{lk.dst_var}")
        return deps, via

    def close(self) -> None:
        for inst in self.instances.values():
            inst.close()
        self.instances = {}


def _components_in_order(names: list[str], deps: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of the graph ``deps`` (node -> its sources), sources
    first; the members of each in the order of ``names``."""
    pos = {n: i for i, n in enumerate(names)}
    edges = [(pos[s], pos[d]) for d, srcs in deps.items() for s in srcs]
    graph = csr_matrix(
        ([1] * len(edges), ([e[0] for e in edges], [e[1] for e in edges])), shape=(len(names), len(names))
    )
    _, label = connected_components(graph, directed=True, connection="strong")
    members: dict[int, list[str]] = {}
    for n in names:
        members.setdefault(int(label[pos[n]]), []).append(n)
    sorter = TopologicalSorter({c: {int(label[pos[s]]) for n in m for s in deps[n]} - {c} for c, m in members.items()})
    return [members[c] for c in sorter.static_order()]
