"""Synchronous (once-per-revolution) components of recorded signals, and balancing (Sec 4.4).

* :func:`synchronous_amplitudes`: in consecutive time windows, the phasor X = 2 mean(x e^{-j beta})
  of each signal (its first harmonic at the rotation frequency) and the mean speed.
* :func:`balancing_matrix`, :func:`estimate_unbalance`: Eq 48-50. With the synchronous bearing
  force compensated away, the rotor position in the rotating frame at the sensors is
  p'_S = C_S [K - W^2 (M - G)]^-1 W^2 B_bal U_bp (with the first ``modes`` modes: all of the
  rotor model's for a model-consistent estimate); stacking the measurements of a run-up gives
  y = T U_bp, solved in the least-squares sense. Where the compensation has not removed the
  synchronous controlled force F (its residual, while it converges or tracks a run-up), the
  known part C_S [K - W^2 (M - G)]^-1 B_b F (:func:`force_receptance`) is subtracted first.
* :func:`synchronous_influence`: the same response for any rotating inputs (modal unbalances,
  a force), with model errors (modal stiffness, sensor sensitivity): the error analysis of
  Eq 51-52.
"""

from __future__ import annotations

import numpy as np

from ..rotor import RotorModel


def synchronous_amplitudes(
    t: np.ndarray, beta: np.ndarray, signals: dict[str, np.ndarray], window: float = 0.1
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """(window centres [s], mean speed [Hz], {name: complex phasor per window})."""
    edges = np.arange(t[0], t[-1] + 1e-12, window)
    idx = np.searchsorted(t, edges)
    centres, speeds = [], []
    out = {k: [] for k in signals}
    rot = np.exp(-1j * beta)
    for a, b in zip(idx[:-1], idx[1:]):
        if b - a < 4:
            continue
        centres.append(0.5 * (t[a] + t[b - 1]))
        speeds.append((beta[b - 1] - beta[a]) / (t[b - 1] - t[a]) / (2 * np.pi))
        for k, x in signals.items():
            out[k].append(2.0 * np.mean(x[a:b] * rot[a:b]))
    return np.array(centres), np.array(speeds), {k: np.array(v) for k, v in out.items()}


def synchronous_influence(
    model: RotorModel,
    speeds_hz: np.ndarray,
    modes: int = 3,
    position_stiffness: float = 0.0,
    inputs: np.ndarray | None = None,
    unbalance: bool = True,
    stiffness_factor: np.ndarray | None = None,
    sensor_gain: tuple[float, float] = (1.0, 1.0),
) -> np.ndarray:
    """(2 N x m): forward synchronous sensor positions [m] per rotating input at each speed,
    diag(sensor_gain) C_S [K - c B_b B_b^T - W^2 (M - G)]^-1 W^2 inputs (Eq 49; without the W^2
    for forces, ``unbalance=False``). ``inputs`` (modes x m) maps the inputs onto the modes:
    the identity (default) gives Lantto's (1999) T_m of the modal unbalances [kg m] (Sec 4.4);
    ``stiffness_factor`` scales each modal stiffness (an error in the FEM's eigenfrequencies),
    ``sensor_gain`` the two sensors' sensitivities."""
    n = modes
    M, G = np.diag(model.M[:n]), model.G[:n, :n]
    k = model.K[:n] * (1.0 if stiffness_factor is None else np.asarray(stiffness_factor, float))
    K = np.diag(k) - position_stiffness * model.B_b[:n] @ model.B_b[:n].T
    Cs = np.diag(np.asarray(sensor_gain, float)) @ model.C_S[:, :n]
    B = np.eye(n) if inputs is None else np.asarray(inputs)
    rows = []
    for f in speeds_hz:
        W2 = (2 * np.pi * f) ** 2
        rows.append(Cs @ np.linalg.solve(K - W2 * (M - G), (W2 if unbalance else 1.0) * B))
    return np.vstack(rows)


def balancing_matrix(
    model: RotorModel, speeds_hz: np.ndarray, modes: int = 3, position_stiffness: float = 0.0
) -> np.ndarray:
    """T of Eq 49 (2 N x planes): the forward sensor response to balancing-plane unbalances [1/1].

    ``position_stiffness`` c [N/m] adds the bearings' negative stiffness -c B_b B_b^T, which
    compensation strategy 3 leaves in place (0 gives Eq 48 as printed).
    """
    return synchronous_influence(model, speeds_hz, modes, position_stiffness, model.B_bal[:modes, :])


def force_receptance(model: RotorModel, speed_hz: float, modes: int, position_stiffness: float = 0.0) -> np.ndarray:
    """(2, 2): forward synchronous sensor positions per forward synchronous bearing force [m/N] at
    ``speed_hz``, C_S [K - c B_b B_b^T - W^2 (M - G)]^-1 B_b (the same model as :func:`balancing_matrix`)."""
    return synchronous_influence(model, [speed_hz], modes, position_stiffness, model.B_b[:modes], unbalance=False)


def estimate_unbalance(
    model: RotorModel,
    speeds_hz: np.ndarray,
    p_rot: np.ndarray,
    modes: int = 3,
    position_stiffness: float = 0.0,
    forces: np.ndarray | None = None,
) -> np.ndarray:
    """Least-squares balancing-plane unbalances U_bp [kg m, complex] from rotating-frame positions.

    ``p_rot`` (N, 2): forward synchronous sensor positions (x + j y in the rotating frame) [m] at
    the sensor ends 1, 2 for each speed; ``forces`` (N, 2): the forward synchronous controlled
    bearing forces [N] where they are not zero (their response is subtracted).
    """
    T = balancing_matrix(model, speeds_hz, modes, position_stiffness)
    p = np.array(p_rot, complex)
    if forces is not None:
        p = p - np.array([force_receptance(model, f, modes, position_stiffness) @ F for f, F in zip(speeds_hz, forces)])
    U, *_ = np.linalg.lstsq(T, p.reshape(-1), rcond=None)
    return U
