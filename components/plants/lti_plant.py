"""Any continuous linear plant x' = A x + B u, y = C x + D u, stepped exactly for inputs held
over each step (the co-simulation's zero-order hold).

A step of length h is ``x <- Phi(h) x + Gamma(h) u``, scipy's zero-order-hold discretization
(``cont2discrete``, the matrix exponential of ``[[A, B], [0, 0]] h``: exact for u constant over
the step); the pair is computed once per distinct h. The ports, states and parameters are named
with their units by the plant's model (:class:`LtiPlantModel`), so one FMU serves every plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete


@dataclass(frozen=True)
class Port:
    """A named input, output, state or parameter: ``unit`` is one of our unit names ('' = none)."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class LtiPlantModel:
    """A plant's equations at given parameter values: matrices and the names of what they act on."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[Port, ...]
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]

    def __post_init__(self):
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        for name, M, shape in (
            ("A", self.A, (n, n)),
            ("B", self.B, (n, m)),
            ("C", self.C, (p, n)),
            ("D", self.D, (p, m)),
        ):
            if np.shape(M) != shape:
                raise ValueError(f"{name} is {np.shape(M)}, expected {shape} for {n} states, {m} inputs, {p} outputs")
            if not np.all(np.isfinite(M)):
                raise ValueError(f"{name} has non-finite entries")

    @property
    def feedthrough(self) -> dict[str, tuple[str, ...]]:
        """output name -> the inputs it depends on directly (D != 0)."""
        return {
            o.name: tuple(i.name for j, i in enumerate(self.inputs) if self.D[k, j] != 0)
            for k, o in enumerate(self.outputs)
        }


class LtiPlant:
    """The state of one plant; :meth:`step` advances it exactly for a held input."""

    def __init__(self, model: LtiPlantModel, x0=None):
        self.model = model
        n = len(model.states)
        self.x = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
        if self.x.shape != (n,):
            raise ValueError(f"initial state has {self.x.size} values for {n} states")
        self._zoh: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def zoh(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) of a step h [s]."""
        if h not in self._zoh:
            m = self.model
            self._zoh[h] = cont2discrete((m.A, m.B, m.C, m.D), h, method="zoh")[:2]
        return self._zoh[h]

    def step(self, h: float, u: np.ndarray) -> None:
        Phi, Gamma = self.zoh(h)
        self.x = Phi @ self.x + Gamma @ u

    def outputs(self, u: np.ndarray) -> np.ndarray:
        return self.model.C @ self.x + self.model.D @ u
