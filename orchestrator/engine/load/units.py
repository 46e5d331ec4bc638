"""Unit checks and conversions of connections (SSP 1.0: units of the same dimension convert).

A unit is known when the FMU's modelDescription defines it in ``UnitDefinitions`` with a
``BaseUnit``: value_SI = factor * value + offset over the exponents of kg, m, s, A, K, mol,
cd, rad. A connection between two different units converts linearly when both are known
and of the same dimension; otherwise it is refused with a message naming both ends.
"""

from __future__ import annotations

from ..errors import UserError
from .fmu import Variable


def conversion(src: Variable, dst: Variable, where: str) -> tuple[float, float] | None:
    """(a, b) with dst = a * src + b, or None when no conversion is needed."""
    if not src.unit or not dst.unit or src.unit == dst.unit:
        return None
    s, d = src.unit_def, dst.unit_def
    missing = [f"{u!r}" for u, x in ((src.unit, s), (dst.unit, d)) if x is None]
    if missing:
        raise UserError(
            f"connection {where}: unit {src.unit!r} differs from {dst.unit!r} and "
            f"{' and '.join(missing)} has no BaseUnit definition in its modelDescription, "
            f"so no conversion is known"
        )
    assert s is not None and d is not None  # (refused above)
    if s.exponents != d.exponents:
        raise UserError(
            f"connection {where}: unit {src.unit!r} and {dst.unit!r} are of different "
            f"dimensions and cannot be converted"
        )
    a = s.factor / d.factor
    b = (s.offset - d.offset) / d.factor
    return None if (a == 1.0 and b == 0.0) else (a, b)
