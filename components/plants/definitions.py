"""The robust-control benchmark plants as linear models (:class:`~.lti_plant.LtiPlantModel`).

* ``two_mass``: the Wie-Bernstein benchmark (Resnik 1991, Ch 3.1, Fig 3.1). Masses m1, m2 [kg]
  joined by a spring k [N/m]; the control force u [N] acts on mass 1, the disturbance force w
  [N] on mass 2; measured y = z = x2, the position of mass 2 [m] (sensor noise v is not
  modelled). States x1, x2 positions [m], x3, x4 velocities [m/s]; positive to the right for
  both masses and forces. z/u = k / (m1 s^2 (m1 s^2 + k (1 + m2/m1))) (Eq 3.1, for m1 = m2).
* ``crane``: Ackermann's crane (1979, Eq 42), linearized for small rope angles. Crab mass m_c,
  load mass m_L [kg], rope length l [m], gravity g [m/s^2]; u [N] the force accelerating the
  crab. States (the text's "sensor coordinates"): x1 crab position [m], x2 crab velocity [m/s],
  x3 rope angle [rad] (positive when the load is ahead of the crab, i.e. load position
  x1 + l x3), x4 its rate [rad/s]:
  x2' = (m_L g / m_c) x3 + u / m_c,  x4' = -omega^2 x3 - u / (m_c l),  omega^2 = (m_c + m_L) g / (m_c l).
  Outputs: the four states and the load position x_load = x1 + l x3 [m].
* ``mass_spring_dashpot``: Resnik's MIMO plant (1991, Ch 4.2, Fig 4.1): three masses m1, m2, m3
  [kg] on six springs of one stiffness k [N/m] and four dashpots of one damping b [N s/m]; mass 1
  is tied to the ground (k1, b1), to mass 2 (k5, b3) and to mass 3 (k2); mass 2 to the ground (k4,
  b2) and to mass 3 (k3); mass 3 to the ground (k6, b4) -- the topology the text's A matrix (its
  rows for masses 1 and 3 are legible) and its pole table (Table 4.1: -0.001 +/- 1j,
  -0.001 +/- 2j, -0.003 +/- 2j for k = 1, b = 0.002) fix. Forces u1 on mass 1, u2 on mass 2
  (control), w on mass 3 (disturbance) [N]; measured y1 = x1, y2 = x3 [m] (also the performance
  outputs z1, z2). States x1..x3 positions [m], v1..v3 velocities [m/s].

Each plant is a :class:`PlantDefinition`: its parameters with units (the FMU's parameters) and
the function building the model from their values. The numbers live in a machine folder
(``plant.toml``: ``model = "<name>"`` and a ``[parameters]`` table).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .lti_plant import LtiPlantModel, Port


@dataclass(frozen=True)
class PlantDefinition:
    name: str
    description: str
    parameters: tuple[Port, ...]
    build: Callable[..., LtiPlantModel]

    def model(self, values: dict[str, float]) -> LtiPlantModel:
        """The model at ``values`` (every parameter by name; unknown or missing names refused)."""
        names = [p.name for p in self.parameters]
        unknown, missing = set(values) - set(names), set(names) - set(values)
        if unknown or missing:
            raise ValueError(
                f"plant {self.name!r}: "
                + "; ".join(
                    s
                    for s in (
                        f"unknown parameter(s) {', '.join(sorted(unknown))}" if unknown else "",
                        f"missing parameter(s) {', '.join(sorted(missing))}" if missing else "",
                    )
                    if s
                )
                + f" (its parameters: {', '.join(names)})"
            )
        for p in self.parameters:
            if not np.isfinite(values[p.name]) or values[p.name] <= 0:
                raise ValueError(f"plant {self.name!r}: {p.name} must be positive, got {values[p.name]}")
        return self.build(**values)


def _two_mass(m1: float, m2: float, k: float) -> LtiPlantModel:
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-k / m1, k / m1, 0, 0], [k / m2, -k / m2, 0, 0]])
    B = np.array([[0, 0], [0, 0], [1 / m1, 0], [0, 1 / m2]])
    C = np.array([[0, 1, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]])
    return LtiPlantModel(
        A,
        B,
        C,
        np.zeros((3, 2)),
        states=(
            Port("x1", "m", "position of mass 1"),
            Port("x2", "m", "position of mass 2"),
            Port("x3", "m/s", "velocity of mass 1"),
            Port("x4", "m/s", "velocity of mass 2"),
        ),
        inputs=(Port("u", "N", "control force on mass 1"), Port("w", "N", "disturbance force on mass 2")),
        outputs=(
            Port("y", "m", "measured position of mass 2"),
            Port("z", "m", "performance output: position of mass 2"),
            Port("x1", "m", "position of mass 1"),
        ),
    )


def _crane(m_c: float, m_L: float, l: float, g: float) -> LtiPlantModel:
    w2 = (m_c + m_L) * g / (m_c * l)
    A = np.array([[0, 1, 0, 0], [0, 0, m_L * g / m_c, 0], [0, 0, 0, 1], [0, 0, -w2, 0]])
    B = np.array([[0], [1 / m_c], [0], [-1 / (m_c * l)]])
    C = np.vstack([np.eye(4), [[1, 0, l, 0]]])
    return LtiPlantModel(
        A,
        B,
        C,
        np.zeros((5, 1)),
        states=(
            Port("x1", "m", "crab position"),
            Port("x2", "m/s", "crab velocity"),
            Port("x3", "rad", "rope angle"),
            Port("x4", "rad/s", "rope angular velocity"),
        ),
        inputs=(Port("u", "N", "force accelerating the crab"),),
        outputs=(
            Port("x1", "m", "crab position"),
            Port("x2", "m/s", "crab velocity"),
            Port("x3", "rad", "rope angle"),
            Port("x4", "rad/s", "rope angular velocity"),
            Port("x_load", "m", "load position x1 + l x3"),
        ),
    )


def _mass_spring_dashpot(m1: float, m2: float, m3: float, k: float, b: float) -> LtiPlantModel:
    K = k * np.array([[3.0, -1, -1], [-1, 3, -1], [-1, -1, 3]])  # k1+k2+k5, k3+k4+k5, k2+k3+k6 on the diagonal
    D = b * np.array([[2.0, -1, 0], [-1, 2, 0], [0, 0, 1]])  # b1+b3, b2+b3, b4
    Mi = np.diag([1 / m1, 1 / m2, 1 / m3])
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ D]])
    B = np.vstack([np.zeros((3, 3)), Mi])
    C = np.array([[1.0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0]])
    return LtiPlantModel(
        A,
        B,
        C,
        np.zeros((2, 3)),
        states=tuple(Port(f"x{i}", "m", f"position of mass {i}") for i in (1, 2, 3))
        + tuple(Port(f"v{i}", "m/s", f"velocity of mass {i}") for i in (1, 2, 3)),
        inputs=(
            Port("u1", "N", "control force on mass 1"),
            Port("u2", "N", "control force on mass 2"),
            Port("w", "N", "disturbance force on mass 3"),
        ),
        outputs=(Port("y1", "m", "measured position of mass 1"), Port("y2", "m", "measured position of mass 3")),
    )


PLANTS = {
    p.name: p
    for p in (
        PlantDefinition(
            "two_mass",
            "Wie-Bernstein two-mass benchmark (Resnik 1991, Ch 3.1)",
            (
                Port("m1", "kg", "mass 1 (the actuated one)"),
                Port("m2", "kg", "mass 2 (the measured one)"),
                Port("k", "N/m", "spring constant"),
            ),
            _two_mass,
        ),
        PlantDefinition(
            "crane",
            "Ackermann's crane, linearized for small rope angles (1979, Eq 42)",
            (
                Port("m_c", "kg", "crab mass"),
                Port("m_L", "kg", "load mass"),
                Port("l", "m", "rope length"),
                Port("g", "m/s2", "gravity"),
            ),
            _crane,
        ),
        PlantDefinition(
            "mass_spring_dashpot",
            "Resnik's MIMO mass-spring-dashpot plant (Resnik 1991, Ch 4.2)",
            (
                Port("m1", "kg", "mass 1"),
                Port("m2", "kg", "mass 2"),
                Port("m3", "kg", "mass 3"),
                Port("k", "N/m", "stiffness of every spring"),
                Port("b", "N.s/m", "damping of every dashpot"),
            ),
            _mass_spring_dashpot,
        ),
    )
}


def definition(name: str) -> PlantDefinition:
    """The plant ``name`` (one of :data:`PLANTS`)."""
    if name not in PLANTS:
        raise ValueError(f"unknown plant model {name!r} (known: {', '.join(PLANTS)})")
    return PLANTS[name]
