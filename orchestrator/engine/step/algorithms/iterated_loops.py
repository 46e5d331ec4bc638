"""Gauss-Seidel coupling with algebraic loops solved by fixed-point iteration.

Instances outside a loop are evaluated as in :class:`~.gauss_seidel.GaussSeidel`. The members of
a loop (a strongly connected component of the feedthrough graph) are evaluated repeatedly at
the communication point, each pass setting their inputs from the latest outputs, until no
output changes by more than ``loop_tolerance`` (relative) or ``loop_max_iterations`` passes
are spent (then the run stops as diverged).
"""

from __future__ import annotations

from ...errors import Diverged
from ..plan import InstancePlan, StepPlan
from .gauss_seidel import GaussSeidel


class IteratedLoops(GaussSeidel):
    def setup(self, plan: StepPlan) -> None:
        self.plan = plan
        loop_of = {i: lp for lp in plan.loops for i in lp}
        self.blocks: list[tuple[list[InstancePlan], bool]] = []
        seen: set[int] = set()
        for i, p in enumerate(plan.instances):
            if i not in loop_of:
                self.blocks.append(([p], False))
            elif i not in seen:
                self.blocks.append(([plan.instances[m] for m in loop_of[i]], True))
                seen |= set(loop_of[i])
        self.rtol, self.max_it = plan.loop_tolerance, plan.loop_max_iterations

    def communicate(self, t: float, due: list[InstancePlan]) -> None:
        due_ids = {id(p) for p in due}
        for block, is_loop in self.blocks:
            members = [p for p in block if id(p) in due_ids]
            if is_loop:
                self._iterate(members, t)
            elif members:
                members[0].set_early(t)
                members[0].read(t)
        for p in due:
            p.set_late(t)

    def _iterate(self, members: list[InstancePlan], t: float) -> None:
        prev = None
        for _ in range(self.max_it):
            for p in members:
                p.set_early(t)
                p.read(t)
            for p in members:
                p.set_late(t)  # the links that close the loop
            now = [x for p in members for x in p.outputs.values]
            if prev is not None and all(
                abs(a - b) <= self.rtol * max(abs(a), abs(b)) + 1e-300 for a, b in zip(now, prev)
            ):
                return
            prev = now
        raise Diverged(
            f"algebraic loop {' -> '.join(p.name for p in members)} did not converge in "
            f"{self.max_it} iterations (relative tolerance {self.rtol:g}) at t = {t:.9g} s"
        )
