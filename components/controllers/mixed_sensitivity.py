"""Resnik's two-loop design (1991, Ch 2, Fig 2.3/3.3): a feedback-path inner loop K_inner that
desensitizes the plant to its parametric uncertainty, then an H-infinity mixed-sensitivity
outer loop K_inf designed on the inner closed loop T_inner = G / (1 + G K_inner).

Sign convention (Fig 3.3): u = u_inf - u_i, u_i = K_inner y, u_inf = K_inf (r - y), so with
r = 0 the whole controller is u = -(K_inf + K_inner) y: one LTI system from the measurement y
to the plant input u, with its minus sign (what an exported controller FMU carries).

The outer loop is python-control's ``mixsyn`` (slycot's H-infinity synthesis) with the weights
W1 on S = (1 + T_inner K_inf)^-1, W2 on K_inf S and W3 on T_inner K_inf S (Eq 3.2, the 1/gamma
scaling folded into the weights by the caller).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def factored_tf(gain: float, num: list[list[float]], den: list[list[float]]):
    """gain * prod(num polynomials) / prod(den polynomials), coefficients highest power first
    (the factored form the text prints, e.g. 1.973 (2.967 s + 1) s^2 / ((.02 s + 1)^2 (.03 s + 1)^2))."""
    import control

    n, d = np.poly1d([gain]), np.poly1d([1.0])
    for f in num:
        n = n * np.poly1d(f)
    for f in den:
        d = d * np.poly1d(f)
    return control.tf(n.coeffs, d.coeffs)


@dataclass(frozen=True)
class TwoLoopDesign:
    inner: object  # K_inner (TransferFunction), u_i = K_inner y
    outer: object  # K_inf (StateSpace), u_inf = K_inf e
    gamma: float  # H-infinity norm of the weighted closed loop the synthesis reached

    def controller(self):
        """u = -(K_inf + K_inner) y as one StateSpace (y in, u out)."""
        import control

        return control.ss(-(control.ss(self.outer) + control.ss(self.inner)))


def inner_closed_loop(plant, inner):
    """T_inner = G / (1 + G K_inner) of a SISO ``plant`` (from u to y) and ``inner``, as a
    minimal StateSpace."""
    import control

    return control.minreal(control.ss(control.feedback(plant, inner)), verbose=False)


def two_loop_design(plant, inner, w1, w2, w3) -> TwoLoopDesign:
    """K_inf by ``mixsyn`` on T_inner of ``plant`` (u to y, nominal) and ``inner``; the weights
    are python-control LTI objects or scalars."""
    import warnings

    import control

    with warnings.catch_warnings():  # python-control's augw still calls its own deprecated connect()
        warnings.simplefilter("ignore", FutureWarning)
        K, _, info = control.mixsyn(inner_closed_loop(plant, inner), w1, w2, w3)
    return TwoLoopDesign(inner, K, float(info[0]))
