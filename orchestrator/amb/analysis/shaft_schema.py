"""The schema of a shaft file (TOML) for ``amb-cosim rotor-fem`` (pydantic): its tables, keys,
types and units, checked before the drawing is built (:func:`check_shaft`). What needs the
whole drawing (node indices in range, two bearings and two sensors, ``nu`` or ``G``) is checked
by :func:`~amb_cosim.components.fem.shaft.shaft_from_dict`. Units SI.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ...engine.config.schema_types import location
from ...engine.errors import UserError

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
#: [m] a length or diameter of the shaft: 1 um to 100 m (the beam formulas take its fourth power;
#: beyond these, squares and fourth powers leave the range of a double)
Dimension = Annotated[float, Field(ge=1e-6, le=100.0, allow_inf_nan=False)]
#: [Pa] a Young's or shear modulus: 1 kPa to 10 TPa (soft rubber to beyond diamond)
Modulus = Annotated[float, Field(ge=1e3, le=1e13, allow_inf_nan=False)]
#: [kg/m^3] a density: 1 to 100,000 (beyond any solid)
Density = Annotated[float, Field(ge=1.0, le=1e5, allow_inf_nan=False)]
Node = Annotated[int, Field(ge=0)]


class _Table(BaseModel):
    model_config = ConfigDict(
        strict=True, extra="forbid", frozen=True, populate_by_name=True, use_attribute_docstrings=True
    )


class Material(_Table):
    """``[material]``: the default of every section (a section may override E, G or nu, rho)."""

    E: Modulus
    """[Pa] Young's modulus (1 kPa to 10 TPa)."""
    nu: Annotated[float, Field(ge=0, lt=0.5)] | None = None
    """Poisson's ratio (give nu or G)."""
    G: Modulus | None = None
    """[Pa] Shear modulus (give nu or G)."""
    rho: Density
    """[kg/m^3] Density (1 to 100,000)."""
    damping_ratio: NonNegative = 0.0
    """Modal damping ratio of every bending mode (also Eq 8's rotating damping; Lantto 1999)."""


class Section(_Table):
    """``[[section]]``: a piece of the shaft, in order from the 1-end, split into ``n`` equal elements."""

    length: Dimension
    """[m] Axial length (1 um to 100 m)."""
    outer_diameter: Dimension
    """[m] Outer diameter (1 um to 100 m)."""
    inner_diameter: Annotated[float, Field(ge=0, le=100.0, allow_inf_nan=False)] = 0.0
    """[m] Bore (below the outer diameter)."""
    n: Annotated[int, Field(ge=1)] = 1
    """Number of Timoshenko beam elements."""
    E: Modulus | None = None
    """[Pa] Young's modulus of this section (default: the material's)."""
    G: Modulus | None = None
    """[Pa] Shear modulus of this section."""
    nu: Annotated[float, Field(ge=0, lt=0.5)] | None = None
    """Poisson's ratio of this section."""
    rho: Density | None = None
    """[kg/m^3] Density of this section."""


class Disk(_Table):
    """``[[disk]]``: a rigid disk at a node (with only a mass: an added point mass)."""

    node: Node
    """Node index: 0 = the 1-end face, one node between each two elements."""
    mass: Annotated[float, Field(gt=0, le=1e6, allow_inf_nan=False)]
    """[kg] Mass (at most 1000 t)."""
    polar_inertia: Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)] = 0.0
    """[kg m^2] Moment of inertia about the shaft axis."""
    transverse_inertia: Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)] = 0.0
    """[kg m^2] Moment of inertia about a diameter through the disk's centre of mass."""
    offset: Annotated[float, Field(ge=-100.0, le=100.0, allow_inf_nan=False)] = 0.0
    """[m] The disk's centre of mass along the axis from its node (+ towards the 2-end)."""


class Station(_Table):
    """``[[station]]``: where the AMB loop meets the rotor. Two bearings and two sensors (ends 1 and
    2 in file order), any number of unbalance (balancing) planes."""

    kind: Literal["bearing", "sensor", "unbalance"]
    """What is there: a bearing's force, a sensor's reading or a balancing plane's unbalance."""
    name: Annotated[str, Field(min_length=1)]
    """Its name, unique per kind (the unbalance planes name the rotor FMU's ``unbalance_<name>``)."""
    node: Node
    """The node it is at."""


class Retainer(_Table):
    """``[retainer]``: the retainer bearings, copied into the rotor data."""

    clearance: Positive
    """[m] Radial clearance."""
    radius: Positive
    """[m] Rotor radius at the retainer (friction torque)."""


class ShaftDoc(BaseModel):
    """A shaft drawing: material, sections, disks, stations and the retainer."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True, use_attribute_docstrings=True)

    name: str = ""
    """The shaft's name."""
    description: str = ""
    """One line on the shaft and its source."""
    material: Material
    """The default material."""
    section: Annotated[list[Section], Field(min_length=1)]
    """The sections, in order from the 1-end."""
    disk: list[Disk] = []
    """Rigid disks and added masses."""
    station: list[Station]
    """Bearings, sensors and balancing planes."""
    retainer: Retainer | None = None
    """The retainer bearings (default: the ``--like`` machine's)."""


def check_shaft(d: dict, source: str) -> None:
    """Raise one :class:`UserError` line naming ``source`` and the key where ``d`` breaks the schema."""
    try:
        ShaftDoc.model_validate(d)
    except ValidationError as e:
        err = e.errors()[0]
        where = location(err["loc"])
        raise UserError(f"{source}: {where}: {err['msg'].lower()}, got {err.get('input')!r}") from None
