"""Linear predictions of a benchmark loop: a plant (python-control StateSpace with named inputs
and outputs) under a controller from its measurement to its control input, as python-control
sees it -- the independent path a co-simulation is checked against."""

from __future__ import annotations

import numpy as np


def closed_loop(plant, controller, u: str | list[str], y: str | list[str], inputs: list[str], outputs: list[str]):
    """The loop ``controller`` (y -> u, its own sign; one name or a list each) around ``plant`` (a
    StateSpace with ``inputs``/``outputs`` names) from the remaining plant ``inputs`` to the plant
    ``outputs`` and u, by ``control.interconnect``."""
    import control

    u, y = ([u] if isinstance(u, str) else list(u)), ([y] if isinstance(y, str) else list(y))
    P = control.ss(
        plant.A,
        plant.B,
        plant.C,
        plant.D,
        inputs=list(plant.input_labels),
        outputs=list(plant.output_labels),
        name="plant",
    )
    K = control.ss(controller.A, controller.B, controller.C, controller.D, inputs=y, outputs=u, name="controller")
    return control.interconnect([P, K], inplist=inputs, outlist=outputs + u, check_unused=False)


def pulse_response(sys, amplitude: float, duration: float, h: float, stop: float, input_index: int = 0):
    """(t, outputs [n_out x n_t]) of the continuous ``sys`` to a pulse of ``amplitude`` for
    ``duration`` (a whole number of steps h) on input ``input_index``, sampled every h up to
    ``stop``: the zero-order-hold discretization at h is exact for such an input."""
    from scipy.signal import cont2discrete

    Ad, Bd, Cd, Dd, _ = cont2discrete((sys.A, sys.B, sys.C, sys.D), h, method="zoh")
    n = round(stop / h) + 1
    on = round(duration / h)
    x = np.zeros(Ad.shape[0])
    out = np.empty((Cd.shape[0], n))
    for k in range(n):
        w = np.zeros(Bd.shape[1])
        if k < on:
            w[input_index] = amplitude
        out[:, k] = Cd @ x + Dd @ w
        x = Ad @ x + Bd @ w
    return np.arange(n) * h, out


def settling_time(t: np.ndarray, z: np.ndarray, band: float) -> float:
    """The last time |z| is outside ``band`` (0 if never)."""
    out = np.nonzero(np.abs(z) >= band)[0]
    return float(t[out[-1]]) if out.size else 0.0


def stability_range(poles_at, lo: float, hi: float, nominal: float, tol: float = 1e-4) -> tuple[float, float]:
    """The interval around ``nominal`` in which ``max Re poles_at(k) < 0``, searched within
    [lo, hi] on a logarithmic grid and refined by bisection to ``tol`` (relative); an end that
    stays stable up to the search bound is returned as that bound."""

    def stable(k):
        return float(np.max(np.real(poles_at(k)))) < 0

    if not stable(nominal):
        raise ValueError(f"unstable at the nominal value {nominal}")

    def edge(a, b):  # a stable, b unstable
        while abs(b - a) > tol * abs(a):
            c = np.sqrt(a * b)
            a, b = (c, b) if stable(c) else (a, c)
        return a

    grid_up = np.geomspace(nominal, hi, 200)
    grid_dn = np.geomspace(nominal, lo, 200)
    up = next((edge(grid_up[i - 1], k) for i, k in enumerate(grid_up) if i and not stable(k)), hi)
    dn = next((edge(grid_dn[i - 1], k) for i, k in enumerate(grid_dn) if i and not stable(k)), lo)
    return dn, up


def sampled_feedback_response(A, B, C, K, x0, h: float, every: int, steps: int):
    """(outputs [n_out x (steps + 1)], u [steps + 1]) of the continuous plant (A, B, C) under
    the sampled-data state feedback u = -K x, sampled every ``every`` steps h and held: exact
    (zero-order hold at h) at every step, the time grid of a co-simulation at step h."""
    from scipy.signal import cont2discrete

    Ad, Bd, *_ = cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), h, method="zoh")
    K = np.atleast_2d(np.asarray(K, float))
    x = np.asarray(x0, float).copy()
    ys, us = np.empty((C.shape[0], steps + 1)), np.empty(steps + 1)
    u = np.zeros(B.shape[1])
    for n in range(steps + 1):
        if n % every == 0:
            u = -K @ x
        ys[:, n], us[n] = C @ x, u[0]
        x = Ad @ x + Bd @ u
    return ys, us
