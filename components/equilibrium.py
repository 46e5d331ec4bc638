"""Levitated static equilibrium of rotor + actuator under gravity, with the sensors at zero.

Integral control settles to zero sensor displacement; the rotor then rests at the deflection
and bearing forces of :meth:`RotorModel.static_deflection`, and each actuator axis holds its
force with a constant control-current reference.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from . import CHANNELS
from .actuator import Actuator
from .rotor import RotorModel


def levitated_references(
    model: RotorModel, gravity: tuple[float, float], omega: float, actuator: Actuator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, F, i_ref): modal coordinates [q_X, q_Y], bearing forces [N] and references [A].

    Raises ValueError when an axis cannot hold its force within +/- i_max.
    """
    q, F = model.static_deflection(gravity, omega)
    p = model.output_matrices()["p"][:, : 2 * model.n] @ q
    i_max = actuator.p.i_max
    i_ref = np.zeros(4)
    if actuator.p.xy_coupling:  # the axes of an end interact: solve them together
        from scipy.optimize import fsolve

        i_ref, info, ok, msg = fsolve(lambda i: actuator.static_force(i, p) - F, np.zeros(4), full_output=True)
        if ok != 1 or np.max(np.abs(actuator.static_force(i_ref, p) - F)) > 1e-6 * max(1.0, np.max(np.abs(F))):
            raise ValueError(f"no static equilibrium with the cross-coupled actuator ({msg})")
        return q, F, i_ref
    for k in range(4):

        def residual(i, k=k):
            ii = np.zeros(4)
            ii[k] = i
            return actuator.static_force(ii, p)[k] - F[k]

        if residual(-i_max) * residual(i_max) > 0:
            raise ValueError(f"the actuator cannot hold {F[k]:.0f} N at {CHANNELS[k]}")
        i_ref[k] = brentq(residual, -i_max, i_max, xtol=1e-12)
    return q, F, i_ref
