"""Timoshenko beam element of a circular (hollow) shaft section, one bending plane.

Element degrees of freedom [w1, t1, w2, t2]: lateral displacement w [m] and rotation t [rad] of
the cross-section at both nodes, t positive where w grows along the axis (t = dw/dz without
shear). With the shear parameter Phi = 12 E I / (kappa G A L^2) (Friedman and Kosmatka 1993,
"An improved two-node Timoshenko beam finite element", Computers & Structures 47(3); the same
matrices as Nelson 1980 for rotating shafts):

* stiffness  K = E I / ((1 + Phi) L^3) [[12, 6L, -12, 6L], [6L, (4+Phi)L^2, -6L, (2-Phi)L^2], ...];
* mass: translational inertia rho A (m1..m6 polynomials in Phi) plus rotary inertia rho I
  (r1..r4), both consistent with the element's (shear-dependent) shape functions;
* gyroscopic matrix of the spinning element: the rotary-inertia matrix with the polar moment
  rho J = 2 rho I in place of rho I, so G = 2 M_rotary (see :mod:`.model` for how it enters).

The shear coefficient of a hollow circle is Cowper's (1966):
kappa = 6 (1 + nu)(1 + m^2)^2 / ((7 + 6 nu)(1 + m^2)^2 + (20 + 12 nu) m^2), m = d_i / d_o.
Phi -> 0 gives the Euler-Bernoulli (Hermite cubic) element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def shear_coefficient(outer_diameter: float, inner_diameter: float, nu: float) -> float:
    """Cowper's shear coefficient kappa [-] of a hollow circular section."""
    m = inner_diameter / outer_diameter
    a = (1.0 + m * m) ** 2
    return 6.0 * (1.0 + nu) * a / ((7.0 + 6.0 * nu) * a + (20.0 + 12.0 * nu) * m * m)


@dataclass(frozen=True)
class Element:
    """One beam element: length [m], section diameters [m], material (E [Pa], G [Pa], rho [kg/m^3])."""

    length: float
    outer_diameter: float
    inner_diameter: float
    E: float
    G: float
    rho: float

    @property
    def area(self) -> float:
        """A [m^2]."""
        return math.pi / 4.0 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def inertia(self) -> float:
        """Diametral area moment I [m^4] (the polar one is 2 I)."""
        return math.pi / 64.0 * (self.outer_diameter**4 - self.inner_diameter**4)

    @property
    def nu(self) -> float:
        return self.E / (2.0 * self.G) - 1.0

    @property
    def phi(self) -> float:
        """Shear parameter Phi = 12 E I / (kappa G A L^2) [-]."""
        kappa = shear_coefficient(self.outer_diameter, self.inner_diameter, self.nu)
        return 12.0 * self.E * self.inertia / (kappa * self.G * self.area * self.length**2)

    def stiffness(self) -> np.ndarray:
        L, p = self.length, self.phi
        k = self.E * self.inertia / ((1.0 + p) * L**3)
        return k * np.array(
            [
                [12.0, 6 * L, -12.0, 6 * L],
                [6 * L, (4 + p) * L * L, -6 * L, (2 - p) * L * L],
                [-12.0, -6 * L, 12.0, -6 * L],
                [6 * L, (2 - p) * L * L, -6 * L, (4 + p) * L * L],
            ]
        )

    def translational_mass(self) -> np.ndarray:
        L, p = self.length, self.phi
        m1 = 13 / 35 + 7 * p / 10 + p * p / 3
        m2 = 11 / 210 + 11 * p / 120 + p * p / 24
        m3 = 9 / 70 + 3 * p / 10 + p * p / 6
        m4 = 13 / 420 + 3 * p / 40 + p * p / 24
        m5 = 1 / 105 + p / 60 + p * p / 120
        m6 = 1 / 140 + p / 60 + p * p / 120
        c = self.rho * self.area * L / (1.0 + p) ** 2
        return c * np.array(
            [
                [m1, m2 * L, m3, -m4 * L],
                [m2 * L, m5 * L * L, m4 * L, -m6 * L * L],
                [m3, m4 * L, m1, -m2 * L],
                [-m4 * L, -m6 * L * L, -m2 * L, m5 * L * L],
            ]
        )

    def rotary_mass(self) -> np.ndarray:
        L, p = self.length, self.phi
        r1 = 6 / 5
        r2 = 1 / 10 - p / 2
        r3 = 2 / 15 + p / 6 + p * p / 3
        r4 = -1 / 30 - p / 6 + p * p / 6
        c = self.rho * self.inertia / (L * (1.0 + p) ** 2)
        return c * np.array(
            [
                [r1, r2 * L, -r1, r2 * L],
                [r2 * L, r3 * L * L, -r2 * L, r4 * L * L],
                [-r1, -r2 * L, r1, -r2 * L],
                [r2 * L, r4 * L * L, -r2 * L, r3 * L * L],
            ]
        )

    def mass(self) -> np.ndarray:
        return self.translational_mass() + self.rotary_mass()

    def gyroscopic(self) -> np.ndarray:
        """The polar-inertia matrix (rho J = 2 rho I): G of the spinning element [kg m^2 per rad]."""
        return 2.0 * self.rotary_mass()
