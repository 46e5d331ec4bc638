"""SI dimensions of unit strings, for units an FMU uses without defining them.

An FMU that defines a unit (``UnitDefinitions`` with a ``BaseUnit``) says what it is; many FMUs
name units only (``unit="N"``). :func:`parse_unit` reads such a name as a product of SI symbols
with optional decimal prefixes and integer exponents, as FMI and SSP write them (``m/s2``,
``m/s^2``, ``kg.m2``, ``N*m``, ``1/s``, ``mm``, ``rad/s``): the exponents of kg, m, s, A, K, mol,
cd, rad and the factor to SI (value_SI = factor * value). Offsets (degC) and names it does not
know give None.
"""

from __future__ import annotations

import math
import re

from .fmu import UnitDef

#: the SI base units of a :class:`UnitDef`'s exponents, in order (as FMI and SSP write them)
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# symbol -> (exponents of kg, m, s, A, K, mol, cd, rad; factor to SI)
_SYMBOLS: dict[str, tuple[tuple[int, ...], float]] = {
    "kg": ((1, 0, 0, 0, 0, 0, 0, 0), 1.0),
    "g": ((1, 0, 0, 0, 0, 0, 0, 0), 1e-3),
    "m": ((0, 1, 0, 0, 0, 0, 0, 0), 1.0),
    "s": ((0, 0, 1, 0, 0, 0, 0, 0), 1.0),
    "min": ((0, 0, 1, 0, 0, 0, 0, 0), 60.0),
    "h": ((0, 0, 1, 0, 0, 0, 0, 0), 3600.0),
    "A": ((0, 0, 0, 1, 0, 0, 0, 0), 1.0),
    "K": ((0, 0, 0, 0, 1, 0, 0, 0), 1.0),
    "mol": ((0, 0, 0, 0, 0, 1, 0, 0), 1.0),
    "cd": ((0, 0, 0, 0, 0, 0, 1, 0), 1.0),
    "rad": ((0, 0, 0, 0, 0, 0, 0, 1), 1.0),
    "deg": ((0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180.0),
    "rev": ((0, 0, 0, 0, 0, 0, 0, 1), 2.0 * math.pi),
    "Hz": ((0, 0, -1, 0, 0, 0, 0, 0), 1.0),
    "N": ((1, 1, -2, 0, 0, 0, 0, 0), 1.0),
    "Pa": ((1, -1, -2, 0, 0, 0, 0, 0), 1.0),
    "J": ((1, 2, -2, 0, 0, 0, 0, 0), 1.0),
    "W": ((1, 2, -3, 0, 0, 0, 0, 0), 1.0),
    "C": ((0, 0, 1, 1, 0, 0, 0, 0), 1.0),
    "V": ((1, 2, -3, -1, 0, 0, 0, 0), 1.0),
    "Ohm": ((1, 2, -3, -2, 0, 0, 0, 0), 1.0),
    "ohm": ((1, 2, -3, -2, 0, 0, 0, 0), 1.0),
    "S": ((-1, -2, 3, 2, 0, 0, 0, 0), 1.0),
    "F": ((-1, -2, 4, 2, 0, 0, 0, 0), 1.0),
    "H": ((1, 2, -2, -2, 0, 0, 0, 0), 1.0),
    "Wb": ((1, 2, -2, -1, 0, 0, 0, 0), 1.0),
    "T": ((1, 0, -2, -1, 0, 0, 0, 0), 1.0),
    "rpm": ((0, 0, -1, 0, 0, 0, 0, 1), 2.0 * math.pi / 60.0),
}
_PREFIXES = {"G": 1e9, "M": 1e6, "k": 1e3, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "n": 1e-9, "p": 1e-12}
_FACTOR = re.compile(r"([A-Za-zµ]+)(?:\^?(-?\d+))?")


def _symbol(name: str) -> tuple[tuple[int, ...], float] | None:
    if name in _SYMBOLS:
        return _SYMBOLS[name]
    if len(name) > 1 and name[0] in _PREFIXES and name[1:] in _SYMBOLS and name[1:] != "kg":
        exps, f = _SYMBOLS[name[1:]]
        return exps, _PREFIXES[name[0]] * f
    return None


def parse_unit(unit: str) -> UnitDef | None:
    """The SI dimension and factor of ``unit`` (see the module docstring), or None."""
    text = unit.strip()
    if not text or text == "1":
        return UnitDef((0,) * len(BASE_UNITS), 1.0, 0.0)
    num, _, den = text.partition("/")
    if "/" in den:
        return None
    exps = [0] * len(BASE_UNITS)
    factor = 1.0
    for part, sign in ((num, 1), (den, -1)):
        part = part.strip()
        if part in ("", "1"):
            if sign == 1 and part == "" and den:
                return None  # "/s"
            continue
        for token in re.split(r"[.* ]+", part):
            m = _FACTOR.fullmatch(token)
            sym = _symbol(m.group(1)) if m else None
            if m is None or sym is None:
                return None
            power = sign * int(m.group(2) or 1)
            exps = [e + power * x for e, x in zip(exps, sym[0])]
            factor *= sym[1] ** power
    return UnitDef(tuple(exps), factor, 0.0)
