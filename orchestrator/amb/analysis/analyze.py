"""``amb-cosim analyze``: linear analysis of a run's system from the same model data.

The loop is assembled by :class:`components.analysis.loop.LinearLoop` from what our FMUs in the
system carry (the machine's rotor data and controller designs) and the parameter values the
``.ssd`` (and the run file's ``[parameters]``) give them: the linear actuator constants (Eq 3:
h_f0, c0, k_cf, L_dyn) and the controller design and gain. What to draw per machine (the
Nyquist-diagram frequencies, the bending-mode band, the maximum speed) is the machine's
``[analysis]`` table. Results per
speed: stability and least-damped closed-loop poles, stable range of a common gain factor (with
and without 10 % sensor-sensitivity error), sensitivity peaks at plant input and output with
their ISO 14839-3 zone, the robust-stability verdict of the generalized Nyquist diagram, and the
closest approach of the numerical ranges to -1; plus the Campbell diagram and the reduced
models of Eq 29-31.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ....components import CHANNELS
from ....components.actuator import Actuator
from ....components.analysis.campbell import campbell
from ....components.analysis.loop import LinearLoop, OperatingPoint
from ....components.analysis.margins import gain_range, iso_zone, per_end_map, sensitivity_peak, sensor_vertices
from ....components.analysis.numerical_range import hull_of_ranges, is_symmetric_loop, support, symmetric_hull
from ....components.analysis.nyquist import (
    disjoint,
    eigenloci,
    forbidden_region,
    negative_real_crossings,
    polygon_from_support,
)
from ....components.analysis.reduced import reduced_models, rotation_angles
from ....components.analysis.structured import structured_support
from ....components.controllers.position import ControllerDesign
from ....components.equilibrium import levitated_references
from ....components.rotor import RotorModel
from ....fmus.packaging.bundle import carried_data
from ....fmus.packaging.export_controller import carried_design
from ...engine.config.runfile import read_run
from ...engine.errors import UserError
from ...engine.load.ssp import read_ssd
from ...engine.load.system import System
from ..runtime.equilibrium import actuator_params, find
from ..runtime.our_fmus import OurFmus

HZ = 2 * np.pi
CHECK_DIRECTIONS = 180  # directions of the separating-axis check (exact supports, 2 deg apart)


@dataclass(frozen=True)
class AnalysisSettings:
    """The ``[analysis]`` table of a machine.toml (what to analyse and draw, per machine)."""

    max_speed: float = 0.0  # [Hz] analysed with 0 Hz by default
    nyquist_frequencies: list[float] = field(default_factory=list)  # [Hz] ranges drawn (Fig 22); [] = 12 log-spaced
    bending_band: tuple[float, float] | None = None  # [Hz] structured diagram band; None = no bending modes

    @classmethod
    def from_dict(cls, d: dict) -> AnalysisSettings:
        band = d.get("bending_band")
        return cls(
            float(d.get("max_speed", 0.0)),
            [float(x) for x in d.get("nyquist_frequencies", [])],
            (float(band[0]), float(band[1])) if band else None,
        )


def _exported_design(ctl, dname: str) -> ControllerDesign:
    """Our LinearLoop's controller from an FMU of ``export_controller`` (ports y_<c> -> i_ref_<c>):
    its continuous design, the sign turned to the analysis' i_ref = -C y."""
    d = carried_design(ctl.path)
    if "continuous" not in d:
        raise UserError(
            f"analyze: controller {ctl.name!r} was exported from a discrete design; the loop "
            f"analysis is continuous-time (export the continuous design with --Ts)"
        )
    ins, outs = [p["name"] for p in d["inputs"]], [p["name"] for p in d["outputs"]]
    want_in, want_out = [f"y_{c}" for c in CHANNELS], [f"i_ref_{c}" for c in CHANNELS]
    if sorted(ins) != sorted(want_in) or sorted(outs) != sorted(want_out):
        raise UserError(
            f"analyze: controller {ctl.name!r} must map {', '.join(want_in)} to {', '.join(want_out)}; "
            f"it has {', '.join(ins)} -> {', '.join(outs)}"
        )
    c = d["continuous"]
    A, B, C, D = (np.atleast_2d(np.asarray(c[k], float)) for k in "ABCD")
    pi, po = [ins.index(n) for n in want_in], [outs.index(n) for n in want_out]
    n = A.shape[0] if A.size else 0
    B, C = B.reshape(n, len(ins))[:, pi], C.reshape(len(outs), n)[po, :]
    return ControllerDesign(
        name=dname, structure="ss", blocks=(), matrices=(A.reshape(n, n), B, -C, -D[np.ix_(po, pi)])
    )


def loop_from_run(
    run: Path | str,
    fmi: int = 2,
    swap: dict[str, Path] | None = None,
    parameters: dict[str, dict] | None = None,
    external_fmus: bool = False,
    at: str = "nominal",
) -> tuple[LinearLoop, float, dict]:
    """(loop, controller gain, description) for the system of a run file (or an ``.ssd``).

    ``at``: ``"nominal"`` takes the actuator's linear constants (Eq 3: h_f0, c0, k_cf / L_dyn0 in
    every channel, what a design is made with); ``"operating-point"`` linearizes a nonlinear
    actuator per channel where the co-simulation rests, the levitated equilibrium under the
    rotor's gravity and speed (:meth:`Actuator.channel_linearization`; a linear actuator is its
    own linearization).

    The loop is built from what our rotor, actuator and controller FMUs of the system carry and
    the parameter values they run with (the ``.ssd`` bindings and the run file's
    ``[parameters]`` applied to the real instances, then ``parameters``: {instance: {name:
    value}}, e.g. a sweep point's; the run's ``[swap]`` FMUs in place, then ``swap``'s), so the
    analysis and the co-simulation share every number.
    The description holds the rotor's start speed ``omega`` [rad/s] among others.
    ``external_fmus`` allows .ssd sources outside the system's folder (see ``System``).
    """
    run = Path(run)
    if run.suffix in (".ssd", ".ssp"):  # a system file: its bindings only
        structure, overrides = read_ssd(run), {}
    else:
        cfg = read_run(run)
        structure, overrides = read_ssd(cfg.system), {k: dict(v) for k, v in cfg.parameters.items()}
        swap = {**cfg.swap, **(swap or {})}  # the run's own [swap], the caller's winning
    for inst, vals in (parameters or {}).items():
        overrides.setdefault(inst, {}).update(vals)
    system = System(structure, resolve=OurFmus(fmi), allow_loops=True, swap=swap, external_fmus=external_fmus)
    try:
        inst = system.instances
        found = {m: find(inst, m, "analyze") for m in ("AmbRotor", "AmbActuator", "AmbController")}
        if found["AmbController"] is None:  # a controller exported from any design
            exported = [i for i in inst.values() if carried_design(i.path) is not None]
            found["AmbController"] = exported[0] if len(exported) == 1 else None
        missing = [m for m, i in found.items() if i is None]
        if missing:
            raise UserError(
                f"analyze needs our rotor, actuator and controller FMUs in {structure.file.name}; "
                f"missing: {', '.join(missing)}"
            )
        for i in found.values():
            i.setup(0.0, 1.0)
            for p, v in {**structure.components[i.name].parameters, **overrides.get(i.name, {})}.items():
                if p in i.variables or i.name not in system.swapped:  # a swapped-in FMU's missing ones are dropped
                    i.set_value(p, v)
            i.enter_init()
        rot, act, ctl = found["AmbRotor"], found["AmbActuator"], found["AmbController"]
        rotor_data = carried_data(rot.path, "rotor")
        settings = carried_data(rot.path, "machine")
        params = actuator_params(act)
        sensor_gain = tuple(float(rot.get_value(f"sensor_gain_{c}")) for c in CHANNELS)
        omega = float(rot.get_value("Omega"))
        gain = float(ctl.get_value("gain"))
        nonlinear = not bool(act.get_value("linear"))
        gravity = float(rot.get_value("g")), math.radians(float(rot.get_value("gravity_angle")))
        if ctl.model_name == "AmbController":
            designs = carried_data(ctl.path, "controllers")
            dname = ctl.get_value("design")
            if dname not in designs:
                raise UserError(f"unknown controller design {dname!r}; known: {', '.join(sorted(designs))}")
            design = ControllerDesign.from_dict(dname, designs[dname])
            table = designs[dname]
        else:
            dname = ctl.model_name
            design = _exported_design(ctl, dname)
            table = None
        controller_instance = ctl.name
    finally:
        system.close()
    if at not in ("nominal", "operating-point"):
        raise ValueError(f"at must be 'nominal' or 'operating-point', got {at!r}")
    rotor = RotorModel.from_dict(rotor_data)
    op = None
    if at == "operating-point" and nonlinear:
        g, ang = gravity
        actuator = Actuator(params)
        try:
            q, _, i_ref = levitated_references(rotor, (g * math.cos(ang), g * math.sin(ang)), omega, actuator)
        except ValueError as e:
            raise UserError(f"analyze --at operating-point: {e}") from None
        pos = rotor.output_matrices()["p"][:, : 2 * rotor.n] @ q
        h_f, c, k, motion = actuator.channel_linearization(i_ref, pos)
        op = OperatingPoint(
            *(tuple(map(float, v)) for v in (h_f, c, k)), tuple(tuple(map(tuple, m)) for m in motion.tolist())
        )
    loop = LinearLoop(rotor, params, design, sensor_gain=sensor_gain, operating_point=op)
    an = AnalysisSettings.from_dict(settings.get("analysis", {}))
    desc = {
        "system": str(structure.file),
        "machine": settings.get("name", ""),
        "controller": dname,
        "controller_instance": controller_instance,
        "design_table": table,  # the design's table of the machine's controllers (None: an exported FMU)
        "max_speed": an.max_speed,
        "settings": an,
        "omega": omega,
        "at": at,
    }
    if op is not None:  # per channel 1x, 2x, 1y, 2y: h_f [N/A], c [N/m], current-loop bandwidth [1/s]
        desc["operating_point"] = {"h_f": list(op.h_f), "c": list(op.c), "k": list(op.k)}
    return loop, gain, desc


def analyze(
    loop: LinearLoop,
    speeds_hz: list[float],
    gain: float = 1.0,
    sensor_error: float = 0.1,
    f_min: float = 1.0,
    f_max: float = 2000.0,
    n_freq: int = 2000,
    settings: AnalysisSettings = AnalysisSettings(),
) -> dict:
    """All results as plain data (see the module docstring)."""
    w = HZ * np.geomspace(f_min, f_max, n_freq)
    gnd_freqs = settings.nyquist_frequencies or list(np.round(np.geomspace(5.0, f_max / 4, 12), 1))
    forb = forbidden_region()
    res: dict = {"gain": gain, "sensor_error": sensor_error, "speeds": {}}
    for f in speeds_hz:
        om = HZ * f
        poles = loop.poles(om, gain)
        osc = poles[(poles.imag > 0)]
        least = sorted(osc, key=lambda s: -s.real / abs(s))[:6]
        lo, hi = gain_range(loop, om)
        lo_e, hi_e = gain_range(loop, om, sensor_error=sensor_error)
        sens = {}
        crossings = negative_real_crossings(w / HZ, eigenloci(gain * loop.open_loop(om, w, "input")))
        for cut in ("input", "output"):
            pk, f_pk = sensitivity_peak(loop, om, w, cut, gain)
            sens[cut] = {"peak": pk, "peak_db": 20 * np.log10(pk), "frequency": f_pk, "zone": iso_zone(pk)}
        verts = np.stack([loop.open_loop(om, w, "input", K_out=K) * gain for K in sensor_vertices(sensor_error)])
        # hull over the sensor-error vertices (closed form for the rotationally symmetric loop)
        symmetric = is_symmetric_loop(verts)
        h = symmetric_hull(verts, CHECK_DIRECTIONS)[0] if symmetric else support(verts, CHECK_DIRECTIONS).max(axis=0)
        clear = disjoint(h, forb)
        # where the unstructured ranges touch the forbidden region, use the structured ones
        touch = np.where(~clear)[0]
        clear_s = clear.copy()
        if touch.size:
            clear_s[touch] = disjoint(structured_support(verts[:, touch], CHECK_DIRECTIONS), forb)
        k_plot = np.array([int(np.argmin(np.abs(w / HZ - fq))) for fq in gnd_freqs])
        ranges = symmetric_hull(verts[:, k_plot], 180)[1] if symmetric else hull_of_ranges(verts[:, k_plot], 180)
        # the bending-mode view of Fig 29: structured ranges around the first bending mode
        if settings.bending_band is not None:
            lo_b, hi_b = settings.bending_band
            k_bend = np.where((w / HZ >= lo_b) & (w / HZ <= hi_b))[0][::2]
            bend = polygon_from_support(structured_support(verts[:, k_bend], 180)) if symmetric else None
        else:
            k_bend, bend = np.array([], int), None
        # distance of -1 to the numerical ranges: -1 outside a convex range at distance
        # max over alpha of (Re(-e^{-j alpha}) - h(alpha)) (0 if inside)
        alpha = 2 * np.pi * np.arange(CHECK_DIRECTIONS) / CHECK_DIRECTIONS
        dist = np.maximum((-np.cos(alpha))[None, :] - h, 0.0).max(axis=1)
        k = int(np.argmin(dist))
        res["speeds"][f"{f:g}"] = {
            "speed_hz": f,
            "stable": bool(np.max(poles.real) < 0),
            "max_real_part": float(np.max(poles.real)),
            "least_damped": [{"frequency": float(s.imag / HZ), "damping": float(-s.real / abs(s))} for s in least],
            "poles": [
                {
                    "real": float(p.real),
                    "imag": float(p.imag),
                    "frequency": float(abs(p.imag) / HZ),
                    "damping": float(-p.real / abs(p)) if abs(p) > 0 else 1.0,
                }
                for p in poles
                if p.imag >= 0
            ],
            "gain_range": [lo, hi],
            "gain_range_sensor_error": [lo_e, hi_e],
            "sensitivity": sens,
            "robustly_stable": bool(np.all(clear_s) and np.max(poles.real) < 0),
            "robust_band_hz": [f_min, f_max],
            "unstructured_hits_hz": [float(x) for x in (w[~clear] / HZ)],
            "structured_hits_hz": [float(x) for x in (w[~clear_s] / HZ)],
            "closest_to_minus_one": {"distance": float(dist[k]), "frequency": float(w[k] / HZ)},
            "negative_real_crossings": crossings,
            "_ranges": dict(zip(gnd_freqs, ranges)),
            "_bending": (w[k_bend] / HZ, bend),
        }
    res["frequencies"] = w / HZ
    k = np.round(np.geomspace(0.2, 5.0, 25), 4)
    sp0 = HZ * (speeds_hz[0] if speeds_hz else 0.0)
    res["per_end_gains"] = {
        "k": k.tolist(),
        "speed_hz": speeds_hz[0] if speeds_hz else 0.0,
        "stable": per_end_map(loop, sp0, k, k).tolist(),
        "stable_with_sensor_error": per_end_map(loop, sp0, k, k, sensor_vertices(sensor_error)).tolist(),
    }
    res["unsupported_critical_speeds_hz"] = loop.rotor.unsupported_critical_speeds().tolist()
    top = max(speeds_hz) if speeds_hz else 0.0
    res["campbell"] = campbell(loop, np.linspace(0.0, max(top, 600.0), 31))
    a1, a2 = rotation_angles(loop.rotor)
    red = reduced_models(
        loop.rotor, loop.actuator.c0, loop.controller.alpha1_deg or -45.0, loop.controller.alpha2_deg or 45.0
    )
    res["reduced"] = {
        "alpha1_deg": a1,
        "alpha2_deg": a2,
        "m_r": list(red.m_r),
        "c_r": list(red.c_r),
        "v_bending": [[float(red.v[0, n]), float(red.v[1, n])] for n in range(2, loop.rotor.n)],
    }
    return res


def public(res: dict) -> dict:
    """The JSON-serializable part of :func:`analyze` results."""

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items() if not k.startswith("_")}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if isinstance(x, np.ndarray):
            return x.tolist()
        if isinstance(x, (np.floating, np.integer)):
            return x.item()
        if isinstance(x, float) and not np.isfinite(x):
            return None
        return x

    return clean({k: v for k, v in res.items() if k != "frequencies"})


def format_table(res: dict, desc: dict, loop: LinearLoop | None = None) -> str:
    lines = [f"system {desc['system']}  controller {desc['controller']}  gain {res['gain']:g}"]
    if loop is not None and loop.operating_point is not None:
        op = loop.operating_point
        lines.append(
            "actuator at the operating point (1x, 2x, 1y, 2y): h_f "
            + "/".join(f"{x:.1f}" for x in op.h_f)
            + " N/A, c "
            + "/".join(f"{x:.3g}" for x in op.c)
            + " N/m, current loop "
            + "/".join(f"{x / (2 * math.pi):.0f}" for x in op.k)
            + " Hz"
        )
    lines += [
        f"{'speed':>7} {'stable':>6} {'gain range':>15} {'w/ sensor err':>15} {'|S|max in':>10} {'|S|max out':>11} {'zone':>5} {'GND robust':>10}",
    ]
    for s in res["speeds"].values():
        g, ge = s["gain_range"], s["gain_range_sensor_error"]
        si, so = s["sensitivity"]["input"], s["sensitivity"]["output"]
        zone = max(si["zone"], so["zone"])
        lines.append(
            f"{s['speed_hz']:>5g}Hz {'yes' if s['stable'] else 'NO':>6} {g[0]:>6.3f}..{g[1]:<7.3f}"
            f"{ge[0]:>6.3f}..{ge[1]:<7.3f} {si['peak']:>10.2f} {so['peak']:>11.2f} {zone:>5} "
            f"{'yes' if s['robustly_stable'] else 'no':>10}"
        )
    for s in res["speeds"].values():
        hits = s["structured_hits_hz"]
        if hits:
            lines.append(
                f"  {s['speed_hz']:g} Hz: the structured numerical ranges touch the forbidden region at "
                f"{', '.join(f'{x:.1f}' for x in hits[:8])} Hz"
            )
    for s in res["speeds"].values():
        c = [x for x in s["negative_real_crossings"] if x["frequency"] < 500][:4]
        if c:
            lines.append(
                f"  {s['speed_hz']:g} Hz: eigenloci cross the negative real axis at "
                + ", ".join(f"{x['value']:.2f} ({x['frequency']:.1f} Hz)" for x in c)
            )
    lines.append("least damped closed-loop modes:")
    for s in res["speeds"].values():
        m = ", ".join(f"{x['frequency']:.1f} Hz ({x['damping']:.4f})" for x in s["least_damped"][:3])
        lines.append(f"  {s['speed_hz']:>5g} Hz: {m}")
    r = res["reduced"]
    lines.append(
        "unsupported critical speeds (Eq 11): "
        + ", ".join(f"{x:.0f} Hz" for x in res["unsupported_critical_speeds_hz"])
    )
    lines.append(
        f"rotation angles (Eq 29) {r['alpha1_deg']:.1f} / {r['alpha2_deg']:.1f} deg; reduced masses "
        f"{r['m_r'][0]:.1f} / {r['m_r'][1]:.1f} kg; stiffnesses {r['c_r'][0]:.3g} / {r['c_r'][1]:.3g} N/m"
    )
    lines.append("sensitivity zones: ISO 14839-3 boundaries as commonly cited (A < 3, B < 4, C < 5, D above)")
    return "\n".join(lines)
