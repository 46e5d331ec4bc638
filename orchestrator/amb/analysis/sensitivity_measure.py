"""``amb-cosim sensitivity``: the sensitivity function measured on the co-simulated machine, the
way a commissioning engineer measures it (ISO 14839-3), beside the linear analysis.

A small multisine (sines on the lines of a record of ``T`` seconds, Schroeder phases: a low crest
factor, Pintelon and Schoukens 2012, Sec 4.2) is added to one channel at a time at the cut:

* ``input``: the controller output, i.e. the actuator's current reference ``actuator.i_ref_<ch>``
  (the ISO 14839-3 injection point). The plant input u = d + i_c (the controller's output
  ``controller.i_ref_<ch>`` plus the injection) is S_in d, S_in = (I + K G)^-1;
* ``output``: the measured displacement, i.e. the controller's input ``controller.y_<ch>``; the
  controller's input y_c = d + y (the sensor ``rotor.y_<ch>`` plus the injection) is S_out d.

After ``settle`` seconds the run's responses are Fourier transformed over the record; column j of
S (4 x 4, channels 1x, 2x, 1y, 2y) at each line is the responses' lines divided by the
injection's. The measured quantity is the largest singular value of S over the lines: the whole
4 x 4 loop (as ``analyze`` reports it) and per axis (the 2 x 2 block of x, of y). Two passes: a
coarse one over log-spaced lines of the band, then a fine one on every line of a record 4 times
as long within +/-6 % of each coarse peak and within +/-1 % of each closed-loop mode of the
linear loop lighter than 2 % damping (a commissioning engineer sweeps slowly there too: such a
peak is narrower than any coarse grid). The run itself -- its system, parameters and start --
is the user's (without its events and inputs), at each speed a constant ``rotor.Omega``; the
record starts after five time constants of the slowest closed-loop mode.

The linear loop of the same run (:func:`.analyze.loop_from_run`, the same code path as
``analyze``) is evaluated at the same lines, and its own peak is found as ``analyze`` finds its
peaks (a grid, then refined between its points).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ....components import CHANNELS
from ....components.analysis.margins import refined_peak, sensitivity
from ...engine.config.runfile import Event, read_run, with_parameters
from ...engine.errors import UserError
from .analyze import loop_from_run

AXES = {"x": [0, 1], "y": [2, 3], "xy": [0, 1, 2, 3]}
#: where the multisine goes and what it is divided into, per cut: (injected input, logged response)
CUTS = {
    "input": ("actuator.i_ref_{ch}", ("controller", "i_ref_{ch}")),
    "output": ("controller.y_{ch}", ("rotor", "y_{ch}")),
}
#: amplitude of each line [A at the input cut, m at the output cut]: small against the bias
#: current (2.75 A) and the gap (0.4 mm) of the shipped machine even where S amplifies
AMPLITUDES = {"input": 0.01, "output": 2e-7}
#: the time before the record: five time constants of the linear loop's slowest closed-loop mode
#: (its transient from the start then spoils no line by more than e^-5), within these bounds [s]
SETTLE = (0.1, 2.0)
#: closed-loop modes of the linear loop lighter than this get a fine window of their own: a peak
#: of damping z is 2 z wide (relative), narrower than any coarse grid
LIGHT = 0.02


@dataclasses.dataclass(frozen=True)
class Measurement:
    """Lines [Hz] and the measured and the linear S (lines x 4 x 4, complex) at one speed."""

    speed_hz: float
    lines: np.ndarray
    measured: np.ndarray
    linear: np.ndarray

    def sigma(self, which: str, axis: str) -> np.ndarray:
        """Largest singular value of S (``which``: measured or linear) of ``axis`` (x, y, xy) per line."""
        return axis_sigma(getattr(self, which), axis)


def axis_sigma(S: np.ndarray, axis: str) -> np.ndarray:
    """The largest singular value of the block of ``axis`` (x, y, xy) of each S (n x 4 x 4)."""
    k = AXES[axis]
    return np.linalg.svd(S[:, k][:, :, k], compute_uv=False)[:, 0]


def schroeder_phases(n: int) -> np.ndarray:
    """[rad] Schroeder's phases of n equal lines: -pi k (k + 1) / n."""
    k = np.arange(n)
    return -np.pi * k * (k + 1) / n


def coarse_lines(f_min: float, f_max: float, n: int, record: float) -> np.ndarray:
    """About ``n`` log-spaced lines [Hz] on the grid 1/record of a record of ``record`` s."""
    df = 1.0 / record
    return np.unique(np.maximum(np.round(np.geomspace(f_min, f_max, n) / df), 1)) * df


def fine_lines(windows: list[tuple[float, float]], record: float) -> np.ndarray:
    """Every line of the grid 1/record within +/-width of each (frequency [Hz], width)."""
    df = 1.0 / record
    out = [np.arange(math.ceil(p * (1 - w) / df), math.floor(p * (1 + w) / df) + 1) * df for p, w in windows]
    return np.unique(np.concatenate(out))


def settle_time(loop, speed_hz: float, gain: float) -> float:
    """[s] Five time constants of the linear loop's slowest closed-loop mode, within :data:`SETTLE`."""
    slowest = float(np.min(-loop.poles(2 * np.pi * speed_hz, gain).real))
    return float(np.clip(5.0 / max(slowest, 1e-9), *SETTLE))


def light_modes(loop, speed_hz: float, gain: float, band: tuple[float, float]) -> list[float]:
    """[Hz] The linear loop's closed-loop modes in ``band`` damped less than :data:`LIGHT`."""
    p = loop.poles(2 * np.pi * speed_hz, gain)
    p = p[p.imag > 0]
    f, z = p.imag / (2 * np.pi), -p.real / np.abs(p)
    return sorted(float(x) for x in f[(z < LIGHT) & (f >= band[0]) & (f <= band[1])])


def _run(cfg, extensions, target: str, lines: np.ndarray, amplitude: float, response, settle: float, record: float):
    """One co-simulation with the multisine on ``target``: (time [s] of the record, the injection,
    the 4 responses (4 x points)) over the record."""
    from ...engine.observe.recorder import MemoryRecorder
    from ...engine.run import load

    inst, var = target.split(".")
    phases = schroeder_phases(len(lines))
    events = [e for e in cfg.events if e.kind == "step" and e.variable == "Omega"]
    events += [
        Event("sine", inst, var, 0.0, {"amplitude": amplitude, "frequency": float(f), "phase_deg": math.degrees(p)})
        for f, p in zip(lines, phases)
    ]
    src, name = response
    cfg = dataclasses.replace(
        cfg,
        events=events,
        stop_time=cfg.start_time + settle + record,
        log_variables={src: [name.format(ch=c) for c in CHANNELS]},
        log_every=1,
    )
    sim = load(cfg, extensions=extensions)
    rec = MemoryRecorder()
    try:
        res = sim.run([rec])
    finally:
        sim.system.close()
    if res.status != "ok":
        raise UserError(f"the measuring run at {lines[0]:g}-{lines[-1]:g} Hz on {target} ended: {res.message}")
    t, h = np.asarray(rec.t), cfg.step
    keep = np.flatnonzero(t >= cfg.start_time + settle - h / 2)[: int(round(record / h))]
    tt = t[keep] - cfg.start_time
    d = np.zeros_like(tt)
    for f, p in zip(lines, phases):
        d += amplitude * np.sin(2 * np.pi * f * tt + p)
    y = np.array([np.asarray(rec[src][name.format(ch=c)])[keep] for c in CHANNELS])
    return tt, d, y


def measure_columns(
    cfg, extensions, cut: str, lines: np.ndarray, amplitude: float, settle: float, record: float
) -> np.ndarray:
    """S (lines x 4 x 4) measured at ``lines`` (on the grid 1/record) with one run per channel."""
    target, response = CUTS[cut]
    S = np.zeros((len(lines), 4, 4), complex)
    for j, ch in enumerate(CHANNELS):
        tt, d, y = _run(cfg, extensions, target.format(ch=ch), lines, amplitude, response, settle, record)
        bins = np.rint(lines * record).astype(int)  # line f sits on bin f record of the record
        D = np.fft.rfft(d)[bins]
        for i in range(4):
            u = y[i] + (d if i == j else 0.0)  # the signal after the summing point
            S[:, i, j] = np.fft.rfft(u)[bins] / D
    return S


def linear_sensitivity(loop, speed_hz: float, gain: float, cut: str, f: np.ndarray) -> np.ndarray:
    """S (len(f) x 4 x 4) of the linear loop at ``f`` [Hz] (:func:`margins.sensitivity`)."""
    return sensitivity(loop, 2 * np.pi * speed_hz, 2 * np.pi * np.asarray(f, float), cut, gain)


def measure(
    run: Path | str,
    speeds_hz: list[float],
    cut: str = "input",
    amplitude: float | None = None,
    band: tuple[float, float] = (10.0, 2000.0),
    record: float = 0.5,
    coarse: int = 80,
    extensions=None,
    step: float | None = None,
    parameters: dict[str, dict] | None = None,
) -> list[Measurement]:
    """The measured and the linear S at each speed (see the module docstring); ``step`` [s] and
    ``parameters`` ({instance: {name: value}}) change the run's macro step and parameters (a finer
    co-simulation of the same machine)."""
    from ..runtime.extensions import amb_extensions

    if cut not in CUTS:
        raise UserError(f"cut must be one of {', '.join(CUTS)}, got {cut!r}")
    extensions = extensions or amb_extensions(native=True)
    amplitude = AMPLITUDES[cut] if amplitude is None else amplitude
    base = read_run(run)
    base = with_parameters(base, parameters or {}, events=[], inputs=[], step=step or base.step)
    loop, gain, _ = loop_from_run(run, at="operating-point")  # the machine as it runs: settling, light modes
    out = []
    for speed in speeds_hz:
        cfg = dataclasses.replace(
            base, events=[Event("step", "rotor", "Omega", base.start_time, {"value": 2 * np.pi * speed})]
        )
        settle = settle_time(loop, speed, gain)
        lines = coarse_lines(*band, coarse, record)
        S = measure_columns(cfg, extensions, cut, lines, amplitude, settle, record)
        windows = [(float(lines[int(np.argmax(axis_sigma(S, a)))]), 0.06) for a in AXES]
        windows += [(f, 0.01) for f in light_modes(loop, speed, gain, band)]
        fine = fine_lines(windows, 4 * record)
        Sf = measure_columns(cfg, extensions, cut, fine, amplitude, settle, 4 * record)
        coarse_only = ~np.isin(lines, fine)  # a line of both passes: the longer record's
        both = np.concatenate([lines[coarse_only], fine])
        order = np.argsort(both)
        lines_all, S_all = both[order], np.concatenate([S[coarse_only], Sf])[order]
        out.append(Measurement(speed, lines_all, S_all, linear_sensitivity(loop, speed, gain, cut, lines_all)))
    return out


def peak(sigma: np.ndarray, lines: np.ndarray) -> tuple[float, float]:
    """(peak, frequency [Hz]) of sigma over the lines, the frequency refined by a parabola
    through the largest line and its neighbours (in log frequency)."""
    k = int(np.argmax(sigma))
    if 0 < k < len(lines) - 1 and lines[k - 1] < lines[k] < lines[k + 1]:
        x, y = np.log(lines[k - 1 : k + 2]), sigma[k - 1 : k + 2]
        a, b, c = np.polyfit(x, y, 2)
        if a < 0:
            xv = -b / (2 * a)
            if x[0] <= xv <= x[2]:
                return float(np.polyval([a, b, c], xv)), float(np.exp(xv))
    return float(sigma[k]), float(lines[k])


def linear_peak(
    loop, speed_hz: float, gain: float, cut: str, axis: str, band: tuple[float, float]
) -> tuple[float, float]:
    """(peak, frequency [Hz]) of the linear sigma of ``axis`` over ``band``: on analyze's grid
    (2000 log-spaced points), refined between them as analyze refines its peaks."""

    def sigma(f):
        return axis_sigma(linear_sensitivity(loop, speed_hz, gain, cut, np.atleast_1d(f)), axis)

    f = np.geomspace(band[0], band[1], 2000)
    return refined_peak(lambda x: float(sigma(x)[0]), f, values=sigma(f))


def flat_band(
    loop, speed_hz: float, gain: float, cut: str, axis: str, peak_hz: float, peak: float, drop: float
) -> tuple[float, float]:
    """The band [Hz] around a linear peak where its sigma stays within ``drop`` (relative) of the
    peak: the frequencies a measurement that differs from the linear loop by ``drop`` in level
    cannot tell apart from the peak's (a broad peak's frequency is ill-conditioned). Each edge is
    bracketed by steps doubling from 1e-5 of the peak frequency, then bisected."""

    def inside(f: float) -> bool:
        return float(axis_sigma(linear_sensitivity(loop, speed_hz, gain, cut, [f]), axis)[0]) >= peak * (1.0 - drop)

    edges = []
    for sign in (-1.0, 1.0):
        step, good = 1e-5 * peak_hz, peak_hz
        while step < 0.5 * peak_hz and inside(peak_hz + sign * step):
            good, step = peak_hz + sign * step, 2 * step
        bad = peak_hz + sign * min(step, 0.5 * peak_hz)
        for _ in range(40):
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if inside(mid) else (good, mid)
        edges.append(good)
    return float(edges[0]), float(edges[1])


def report(measurements: list[Measurement], loop, gain: float, cut: str, band: tuple[float, float]) -> list[dict]:
    """One row per speed and axis: the measured and the linear peak, their differences, and the
    band around the linear peak where the linear sigma is within the level difference (at least
    0.1 %) of its peak (:func:`flat_band`)."""
    rows = []
    for m in measurements:
        for axis in AXES:
            level, freq = peak(m.sigma("measured", axis), m.lines)
            lin_level, lin_freq = linear_peak(loop, m.speed_hz, gain, cut, axis, band)
            drop = max(abs(level / lin_level - 1.0), 1e-3)
            flat = flat_band(loop, m.speed_hz, gain, cut, axis, lin_freq, lin_level, drop)
            rows.append(
                {
                    "speed_hz": m.speed_hz,
                    "axis": axis,
                    "measured_peak": level,
                    "measured_frequency_hz": freq,
                    "linear_peak": lin_level,
                    "linear_frequency_hz": lin_freq,
                    "level_difference": level / lin_level - 1.0,
                    "frequency_difference": freq / lin_freq - 1.0,
                    "flat_band_hz": flat,
                    "within_flat_band": bool(flat[0] <= freq <= flat[1]),
                }
            )
    return rows


def format_report(rows: list[dict], cut: str) -> str:
    lines = [
        f"sensitivity at the plant {cut}, largest singular value: measured by co-simulation / linear loop",
        f"{'speed':>7} {'axis':>4} {'measured':>9} {'at [Hz]':>9} {'linear':>8} {'at [Hz]':>9} {'level':>8} {'freq':>8}"
        f"  {'flat band [Hz]':>15}",
    ]
    for r in rows:
        lines.append(
            f"{r['speed_hz']:>5g}Hz {r['axis']:>4} {r['measured_peak']:>9.3f} {r['measured_frequency_hz']:>9.1f} "
            f"{r['linear_peak']:>8.3f} {r['linear_frequency_hz']:>9.1f} {r['level_difference']:>+8.2%} "
            f"{r['frequency_difference']:>+8.2%}  {r['flat_band_hz'][0]:>7.1f}-{r['flat_band_hz'][1]:<7.1f}"
        )
    lines.append("axis xy: the whole 4 x 4 loop (as analyze reports it); x, y: the 2 x 2 block of one axis")
    lines.append(
        "flat band: where the linear sigma is within the level difference (at least 0.1 %) of its peak, "
        "the frequencies such a measurement cannot tell from the peak's"
    )
    return "\n".join(lines)


def write_table(measurements: list[Measurement], path: Path) -> Path:
    """CSV: speed, frequency and the measured and linear largest singular values per axis."""
    with open(path, "w") as f:
        f.write("speed_hz,frequency_hz," + ",".join(f"{w}_{a}" for w in ("measured", "linear") for a in AXES) + "\n")
        for m in measurements:
            cols = [m.sigma(w, a) for w in ("measured", "linear") for a in AXES]
            for k, fr in enumerate(m.lines):
                f.write(",".join(repr(float(x)) for x in (m.speed_hz, fr, *(c[k] for c in cols))) + "\n")
    return path
