"""Coupling algorithms: how the inputs and outputs of the instances due at a communication
point are exchanged (libcosim's *algorithm*).

Call order: ``early(...)`` while the plan is built (which inputs are set before the
destination's outputs are read), ``setup(plan)`` once, then ``communicate(t, due)`` at every
communication point t_k before the master records t_k and steps the due instances.
After ``communicate`` the outputs of every due instance are consistent at t_k and every input
of a due instance holds the value it keeps over the coming step.
"""

from __future__ import annotations

from typing import Protocol

from ..plan import InstancePlan, StepPlan
from .gauss_seidel import GaussSeidel
from .iterated_loops import IteratedLoops
from .jacobi import Jacobi


class Algorithm(Protocol):
    def early(self, src_position: int, dst_position: int, dst_has_feedthrough: bool) -> bool:
        """Is an input of the destination set before its outputs are read?"""

    def setup(self, plan: StepPlan) -> None: ...
    def communicate(self, t: float, due: list[InstancePlan]) -> None: ...


def algorithm_for(coupling: str, has_loops: bool) -> Algorithm:
    """The algorithm of a run file's ``coupling`` ("gauss-seidel" or "jacobi")."""
    if coupling == "jacobi":
        return Jacobi()
    return IteratedLoops() if has_loops else GaussSeidel()


__all__ = ["Algorithm", "GaussSeidel", "IteratedLoops", "Jacobi", "algorithm_for"]
