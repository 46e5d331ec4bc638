"""The linear analysis of a sweep point (``[outputs] analysis = true``): the point's loop from the
same FMUs and parameter values as its run (:func:`..amb.analyze.loop_from_run`: the actuator's
force factors, x-y coupling and eddy-current lag, the rotor's sensor gains and speed included), at
the speed the point's rotor runs at (its ``Omega`` start value [rad/s], reported in Hz): linear
stability at the point's loop gain, the real part of the least damped closed-loop pole [1/s], the
stable range of the common gain factor, the peak of the output sensitivity sigma_max(S(jw)) (the
grid's largest local maxima refined by a bounded search: a lightly damped mode's peak is narrower
than any grid) with its frequency [Hz] and its ISO 14839-3 zone (both only where the loop is stable: zone "unstable" otherwise), and the
sigma_max(S(jw)) curve for the envelope over the sweep (drawn by :func:`.pictures.envelope_picture`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...components.analysis.loop import LinearLoop
from ...components.analysis.margins import gain_range, iso_zone, sensitivity_peak, sensitivity_sigma
from ..amb.analysis.analyze import loop_from_run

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


def speed_tag(speed_hz: float) -> str:
    """The key of a speed's sensitivity curve, e.g. "540Hz"."""
    return f"{speed_hz:.4g}Hz"


def point_analysis(run: Path | str, values: dict, external_fmus: bool = False) -> tuple[dict, dict]:
    """(figures, {speed tag: sigma_max(S) at :data:`FREQUENCIES`}) of one point."""
    loop, gain, desc = loop_from_run(run, parameters=instance_parameters(values), external_fmus=external_fmus)
    return loop_figures(loop, desc["omega"], gain)


def loop_figures(loop: LinearLoop, om: float, gain: float) -> tuple[dict, dict]:
    """The figures of :func:`point_analysis` of a loop at speed ``om`` [rad/s] and controller gain."""
    w = HZ * FREQUENCIES
    lo, hi = gain_range(loop, om)

    sigma = sensitivity_sigma(loop, om, w, "output", gain)
    pk, f_pk = sensitivity_peak(loop, om, w, "output", gain, sigma)  # (as analyze takes it)
    pole = float(loop.poles(om, gain)[-1].real)
    stable = pole < 0.0
    figures = {
        "analysis.speed_Hz": om / HZ,
        "analysis.stable": stable,
        "analysis.pole_real": pole,
        "analysis.gain_min": float(lo),
        "analysis.gain_max": float(hi),
        "analysis.S_peak": pk if stable else None,
        "analysis.S_peak_Hz": f_pk if stable else None,
        "analysis.zone": iso_zone(pk) if stable else "unstable",
    }
    return figures, {speed_tag(om / HZ): sigma.tolist()}
