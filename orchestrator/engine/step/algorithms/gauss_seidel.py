"""Gauss-Seidel coupling (our default): the zero-order-hold sampled interconnection.

In feedthrough order, each due instance gets the inputs whose sources are already evaluated at
t_k (plus event manipulations), then its outputs are read; inputs fed by instances later in the
order (no feedthrough) are set afterwards. A linear loop co-simulated this way is exactly the
discrete-time loop of the components' exact discretizations.
"""

from __future__ import annotations

from ..plan import InstancePlan, StepPlan


class GaussSeidel:
    def early(self, src_position: int, dst_position: int, dst_has_feedthrough: bool) -> bool:
        return dst_has_feedthrough and src_position < dst_position

    def setup(self, plan: StepPlan) -> None:
        self.plan = plan

    def communicate(self, t: float, due: list[InstancePlan]) -> None:
        for p in due:
            for b in p.early:  # (p.set_early inlined: this runs every macro step)
                b.apply(t)
            p.read(t)
        for p in due:
            for b in p.late:
                b.apply(t)
