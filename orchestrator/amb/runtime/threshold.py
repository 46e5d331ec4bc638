"""Reading a stability threshold off a staircase run (Lantto 1999 Fig 35).

A disturbance amplitude held at ``levels[k]`` from ``start + k dwell`` on: the threshold is the
first level during which the rigid-body motion at the magnets (any |p_*|, the 500 Hz forced
vibration is about a micrometre) exceeds ``limit``.
"""

from __future__ import annotations

import numpy as np


def staircase_threshold(
    t: np.ndarray, p: dict[str, np.ndarray], start: float, dwell: float, levels: list[float], limit: float = 20e-6
) -> float | None:
    """The level at which stability is lost, or None if it never is."""
    mag = np.max(np.abs(np.vstack(list(p.values()))), axis=0)
    for k, lvl in enumerate(levels):
        m = (t >= start + k * dwell) & (t < start + (k + 1) * dwell)
        if m.any() and np.max(mag[m]) > limit:
            return float(lvl)
    return None
