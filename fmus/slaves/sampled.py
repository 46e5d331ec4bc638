"""What our discrete controller slaves share: a component ``self.ctrl`` with ``output(u)``,
``update(u)``, a sample period ``Ts`` [s] and a ``gain``; inputs ``self._in``, outputs ``self._out``
(slices of ``values``), the tunable gain ``self.par_gain``.
"""

from __future__ import annotations

import numpy as np

from .base import AmbSlave
from .fmi import Status


class SampledControllerSlave(AmbSlave):
    """Steps ``self.ctrl`` a whole number of samples per doStep, the input held over them."""

    def _after_set(self, vrs):
        if self._ready:
            self.ctrl.gain = self.values[self.par_gain]

    def refresh_outputs(self):
        self.values[self._out] = self.ctrl.output(np.array(self.values[self._in])).tolist()
        self._dirty = False

    def step(self, current_time, step_size):
        n = round(step_size / self.ctrl.Ts)
        if n < 1 or abs(n * self.ctrl.Ts - step_size) > 1e-9 * max(step_size, 1e-12) + 1e-15:
            self.log(f"step {step_size} s is not a multiple of the sample period Ts = {self.ctrl.Ts} s", Status.error)
            return False
        u = np.array(self.values[self._in])
        for _ in range(n):
            self.ctrl.update(u)
        self._dirty = True
        return True
