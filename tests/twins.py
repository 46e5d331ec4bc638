"""Comparing two recordings of the same run port by port."""

import numpy as np


def port_peaks(signals: dict) -> dict:
    """Peak |value| per port group of a topic (y_1x .. y_2y share one: a channel at rest has no
    scale of its own)."""
    peaks = {}
    for k, v in signals.items():
        if k != "t":
            g = k.rsplit("_", 1)[0]
            peaks[g] = max(peaks.get(g, 0.0), float(np.max(np.abs(v))))
    return peaks
