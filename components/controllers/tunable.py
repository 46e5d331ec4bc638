"""The numbers of a controller design named, so a tuner can read and change them.

A design is a table of ``controllers.toml`` (see :class:`.position.ControllerDesign`). Its
numeric entries are named by their place:

* a top-level number by its key: ``alpha1_deg``;
* a factor of a SISO block (``C``, ``C1``, ``C2``) by block, factor kind and parameter:
  ``C1.pid.kp``, ``C2.lowpass2.f``; where a block has the same kind twice, the second and later
  ones are numbered from 2: ``C.biquad2.f_num``;
* an entry of a matrix or list (``ss``/``tf`` designs: ``A``, ``num``, ...) by its indices:
  ``num.0.1.2`` (output 0, input 1, coefficient 2) or ``num.2`` for a flat list.

The values keep the design's units (Hz for the factors' corners, A/m for kp, A s/m for kd, s for
ti, td, tau; degrees for the rotation angles).
"""

from __future__ import annotations

import copy
from numbers import Real

#: keys of a design table that are not numbers to tune
_NOT_NUMBERS = {"description", "structure", "includes_amplifier_lag", "kind"}


def _is_number(v) -> bool:
    return isinstance(v, Real) and not isinstance(v, bool)


def _factor_names(block: list[dict]) -> list[str]:
    seen: dict[str, int] = {}
    names = []
    for f in block:
        k = str(f.get("kind", "factor"))
        seen[k] = seen.get(k, 0) + 1
        names.append(k if seen[k] == 1 else f"{k}{seen[k]}")
    return names


def _walk(name: str, path: tuple, v, out: dict[str, tuple]) -> None:
    """Collect {name: path} of the numbers below ``v`` (path: the keys and indices that reach
    the number from the design table)."""
    if _is_number(v):
        out[name] = path
    elif isinstance(v, dict):
        for k, x in v.items():
            if k not in _NOT_NUMBERS:
                _walk(f"{name}.{k}" if name else str(k), (*path, k), x, out)
    elif isinstance(v, list):
        factors = bool(v) and all(isinstance(f, dict) and "kind" in f for f in v)
        labels = _factor_names(v) if factors else [str(i) for i in range(len(v))]
        for i, (label, x) in enumerate(zip(labels, v)):
            _walk(f"{name}.{label}", (*path, i), x, out)


def parameter_paths(design: dict) -> dict[str, tuple]:
    """{name: path} of every number of ``design`` (a ``controllers.toml`` table)."""
    out: dict[str, tuple] = {}
    _walk("", (), design, out)
    return out


def parameter_values(design: dict) -> dict[str, float]:
    """{name: value} of every number of ``design``."""
    out = {}
    for name, path in parameter_paths(design).items():
        v = design
        for p in path:
            v = v[p]
        out[name] = float(v)
    return out


def with_values(design: dict, values: dict[str, float]) -> dict:
    """A copy of ``design`` with the named numbers set to ``values`` (ValueError for a name the
    design has not, with the names it has)."""
    paths = parameter_paths(design)
    unknown = [n for n in values if n not in paths]
    if unknown:
        raise ValueError(
            f"the design has no parameter {', '.join(map(repr, unknown))}; its parameters: {', '.join(paths)}"
        )
    out = copy.deepcopy(design)
    for name, v in values.items():
        *head, last = paths[name]
        node = out
        for p in head:
            node = node[p]
        node[last] = float(v)
    return out
