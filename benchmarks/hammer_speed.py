"""Speed of the hammer scenario: FMUs + orchestrator versus the same components stepped directly.

The scenario of models/lantto/hammer.toml (nonlinear actuator, Eq 34 controller, levitated
start, 2.5 N s hammer at the 1-end) over 0.5 s at a 100 us macro step (controller sampled at
100 us), run in one process:

* cosim   : our FMUs through fmpy, stepped by the orchestrator, every step logged to MCAP;
* direct  : the same component objects stepped in plain Python with the same zero-order-hold
            sequence, every step logged to MCAP with the same JSON messages.

Both are also timed without logging. Prints wall times, real-time factors and the ratios, and
checks that both paths produce the same peak displacement. Usage:

    python benchmarks/hammer_speed.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.writer import Writer

from amb_cosim import models
from amb_cosim.components.actuator import Actuator, ActuatorParams  # noqa: E402
from amb_cosim.components.controllers.position import ControllerDesign, PositionController  # noqa: E402
from amb_cosim.components.equilibrium import levitated_references  # noqa: E402
from amb_cosim.components.rotor import Rotor, RotorModel  # noqa: E402
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions  # noqa: E402
from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure  # noqa: E402
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.runfile import read_run  # noqa: E402
from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder  # noqa: E402
from amb_cosim.orchestrator.engine.readback.readback import read_signals  # noqa: E402
from amb_cosim.orchestrator.engine.run import load  # noqa: E402

STOP, STEP = 0.5, 1e-4
HAMMER = dict(time=0.01, amplitude=2500.0, duration=1e-3)


def cosim_config():
    cfg = read_run(models.SHIPPED / "hammer.toml")
    cfg.stop_time, cfg.step = STOP, STEP
    cfg.parameters.setdefault("controller", {})["Ts"] = STEP
    return cfg


def run_cosim(mcap: Path | None) -> float:
    sim = load(cosim_config(), extensions=amb_extensions())
    try:
        t0 = time.perf_counter()
        res = sim.run([McapRecorder(mcap)] if mcap else [])
        wall = time.perf_counter() - t0
    finally:
        sim.system.close()
    assert res.status == "ok", res.message
    return wall


def run_direct(mcap: Path | None) -> float:
    rm = RotorModel.from_dict(models.load("lantto", "rotor"))
    act = Actuator(ActuatorParams.from_dict(models.load("lantto", "actuator")), linear=False)
    design = ControllerDesign.from_dict("eq34", models.load("lantto", "controllers")["eq34"])
    rotor = Rotor(rm, gravity=(0.0, -9.81))
    ctrl = PositionController(design, STEP, "tustin")
    _, _, i_ref0 = levitated_references(rm, rotor.gravity, 0.0, act)
    rotor.set_levitated()
    act.set_steady(i_ref0)
    ctrl.set_steady(i_ref0)
    names = {
        "rotor": [f"{k}_{c}" for k in "ypv" for c in ("1x", "2x", "1y", "2y")] + ["beta"],
        "actuator": [
            f"{k}_{c}" for k in ("F", "i_up", "i_dn", "V_up", "V_dn", "sat") for c in ("1x", "2x", "1y", "2y")
        ],
        "controller": [f"i_ref_{c}" for c in ("1x", "2x", "1y", "2y")],
    }
    if mcap:
        f = open(mcap, "wb")
        w = Writer(f)
        w.start(library="amb-cosim benchmark")
        chans = {}
        for inst, ns in names.items():
            sid = w.register_schema(f"amb_cosim.{inst}", "jsonschema", b'{"type":"object"}')
            chans[inst] = (
                w.register_channel(f"/{inst}", "json", sid),
                "{" + ",".join(['"t":%.17g'] + [f'"{n}":%.17g' for n in ns]) + "}",
            )
    n = int(round(STOP / STEP))
    Fd = np.zeros(4)
    t0 = time.perf_counter()
    for k in range(n + 1):
        t = k * STEP
        out = rotor.outputs()
        y, p, v = out[:4], out[4:8], out[8:12]
        i_ref = ctrl.output(y)
        F = act.force(p)
        if mcap:
            lt = int(round(t * 1e9))
            cur, V = act.i_coil, act.V_coil
            vals = {
                "rotor": (*out.tolist(), rotor.beta),
                "actuator": (*F.tolist(), *cur, *V, *act.sat),
                "controller": tuple(i_ref.tolist()),
            }
            for inst, (cid, fmt) in chans.items():
                w.add_message(cid, lt, (fmt % (t, *vals[inst])).encode(), lt, k)
        if k == n:
            break
        Fd[0] = HAMMER["amplitude"] if HAMMER["time"] - 1e-7 <= t < HAMMER["time"] + HAMMER["duration"] - 1e-7 else 0.0
        rotor.step(STEP, F, Fd)
        act.step(STEP, i_ref.tolist(), p.tolist(), v.tolist())
        ctrl.update(y)
    wall = time.perf_counter() - t0
    if mcap:
        w.finish()
        f.close()
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant; the best is reported")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    ensure(models.machine(models.SHIPPED))  # build outside the timing
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        res = {}
        for name, fn in (
            ("cosim+mcap", lambda: run_cosim(tmp / "c.mcap")),
            ("direct+mcap", lambda: run_direct(tmp / "d.mcap")),
            ("cosim", lambda: run_cosim(None)),
            ("direct", lambda: run_direct(None)),
        ):
            res[name] = min(fn() for _ in range(a.repeat))
        sc, sd = read_signals(tmp / "c.mcap"), read_signals(tmp / "d.mcap")
    steps = int(round(STOP / STEP))
    print(f"hammer scenario: {STOP} s simulated, {steps} macro steps of {STEP * 1e6:.0f} us, best of {a.repeat}")
    print(f"{'variant':<14}{'wall [s]':>10}{'us/step':>10}{'real-time factor':>18}")
    for name, wall in res.items():
        print(f"{name:<14}{wall:>10.3f}{wall / steps * 1e6:>10.1f}{STOP / wall:>18.2f}")
    print(f"ratio FMU/direct, full MCAP logging: {res['cosim+mcap'] / res['direct+mcap']:.2f}")
    print(f"ratio FMU/direct, no logging:        {res['cosim'] / res['direct']:.2f}")
    diff = max(np.max(np.abs(sc["/rotor"][k] - sd["/rotor"][k])) for k in ("y_1x", "y_2x", "y_1y", "y_2y"))
    print(
        f"peak |y_1x| {np.max(np.abs(sc['/rotor']['y_1x'])) * 1e6:.3f} um; largest cosim-direct difference "
        f"of the sensor signals {diff:.1e} m"
    )


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
