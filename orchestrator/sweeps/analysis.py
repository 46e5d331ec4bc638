"""The linear analysis of a sweep point (``[outputs] analysis = true``): the point's loop from the
same FMUs and parameter values as its run (:func:`..amb.analyze.loop_from_run`), at zero speed and
at the machine's maximum speed: linear stability at the point's loop gain, the stable gain range
of the design, the peak of the output sensitivity sigma_max(S(jw)) and its ISO 14839-3 zone (both
only where the loop is stable: zone "unstable" otherwise), and the sigma_max(S(jw)) curve for the
envelope over the sweep (drawn by :func:`.pictures.envelope_picture`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...components.analysis.margins import gain_range, iso_zone
from ..amb.analyze import loop_from_run

HZ = 2 * np.pi
#: frequencies [Hz] of the sensitivity curves
FREQUENCIES = np.geomspace(1.0, 2000.0, 400)


def instance_parameters(values: dict) -> dict[str, dict]:
    """{instance: {parameter: value}} of a point's ``instance.parameter`` values."""
    out: dict[str, dict] = {}
    for name, v in values.items():
        if "." in name:
            inst, par = name.split(".", 1)
            out.setdefault(inst, {})[par] = v
    return out


def point_analysis(run: Path | str, values: dict) -> tuple[dict, dict]:
    """(figures, {"<speed>Hz": sigma_max(S) at :data:`FREQUENCIES`}) of one point."""
    loop, gain, desc = loop_from_run(run, parameters=instance_parameters(values))
    figures, curves = {}, {}
    w = HZ * FREQUENCIES
    for f in sorted({0.0, float(desc["max_speed"] or 0.0)}):
        om = HZ * f
        tag = f"{f:g}Hz"
        lo, hi = gain_range(loop, om)
        L = gain * loop.open_loop(om, w, "output")
        sigma = np.linalg.svd(np.linalg.inv(np.eye(4) + L), compute_uv=False)[:, 0]
        pk = float(np.max(sigma))
        stable = bool(loop.is_stable(om, gain))
        figures.update({f"analysis.stable_{tag}": stable, f"analysis.gain_min_{tag}": float(lo),
                        f"analysis.gain_max_{tag}": float(hi), f"analysis.S_peak_{tag}": pk if stable else None,
                        f"analysis.zone_{tag}": iso_zone(pk) if stable else "unstable"})
        curves[tag] = sigma.tolist()
    return figures, curves
