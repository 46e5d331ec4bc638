"""Jacobi coupling, the scheme of libcosim's and ecos' fixed-step algorithms.

At t_k every due instance's outputs are read first (feedthrough outputs therefore still see the
inputs of the previous step), then every input is set from them. Each direct-feedthrough link
adds one macro step of delay; use it to compare with those masters.
"""

from __future__ import annotations

from ..plan import InstancePlan, StepPlan


class Jacobi:
    def early(self, src_position: int, dst_position: int, dst_has_feedthrough: bool) -> bool:
        return False

    def setup(self, plan: StepPlan) -> None:
        self.plan = plan

    def communicate(self, t: float, due: list[InstancePlan]) -> None:
        for p in due:
            p.read(t)
        for p in due:
            for b in p.late:
                b.apply(t)
