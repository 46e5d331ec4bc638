"""Speed of three masters on the same system, FMUs and steps: ours, ecos (ecospy), libcosim (libcosimpy).

The hammer system with the linear actuator (Eq 34 controller, levitated start, 2.5 N s
pulse at the 1-end in x), 0.1 s at a 10 us macro step (10 000 steps), exported once with
``export-ssp`` and run:

* ours (jacobi)       : our orchestrator with ``coupling = "jacobi"``, the scheme of the other two;
* ours (gauss-seidel) : our default ordering (feedthrough resolved within a communication point);
* ecos, libcosim      : the exported .ssp, the pulse applied between steps through their APIs.

No run logs anything (our orchestrator has no observer; the others step between pulse edges
in one call). Each master runs in a fresh process; ecos and libcosim step their FMUs on a
thread pool, which with Python FMUs (one GIL) costs more than it gives on this machine, so
they are measured both on all cores and pinned to one core. Prints wall time per step, the
ratios, and the largest difference of the final sensor readings against ours (jacobi). Usage:

    python benchmarks/masters_speed.py [--repeat 3] [--fmi 2|3] [--native] [--quick]

With ``--fmi 3 --native`` our loop also runs the native FMI 2.0 builds, and the ratio of the two
versions is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests")]  # tests/other_masters.py: how ecos and libcosim are driven

from amb_cosim.fmus.packaging.bundle import cache_dir  # noqa: E402
from amb_cosim.models import SHIPPED, machine  # noqa: E402
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions  # noqa: E402
from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure  # noqa: E402
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.runfile import read_run  # noqa: E402
from amb_cosim.orchestrator.engine.export_ssp import export_ssp  # noqa: E402
from amb_cosim.orchestrator.engine.observe.recorder import MemoryRecorder  # noqa: E402
from amb_cosim.orchestrator.engine.run import load  # noqa: E402

from other_masters import run_ecos, run_libcosim  # noqa: E402

STOP, STEP = 0.1, 1e-5
PULSE = ("rotor", "Fd_1x", 0.005, 1e-3, 2500.0)
SENSORS = [("rotor", f"y_{c}") for c in ("1x", "2x", "1y", "2y")]


def run_file(tmp: Path, coupling: str, fmus: Path, fmi: int, native: bool = False, name: str = "") -> Path:
    """The run of one coupling (file ``<name or coupling>.toml``); FMI 3.0: our FMUs of ``fmus``
    swapped in (the system names FMI 2.0 builds)."""
    swap = ""
    if fmi == 3:
        swap = "[swap]\n" + "".join(
            f'{n} = "{(fmus / f"{m}.fmu").as_posix()}"\n'
            for n, m in (("rotor", "AmbRotor"), ("actuator", "AmbActuator"), ("controller", "AmbController"))
        )
    p = tmp / f"{name or coupling}.toml"
    p.write_text(
        ("native = true\n" if native and fmi == 2 else "")
        + f"""system = "{(SHIPPED / "system.ssd").as_posix()}"
stop_time = {STOP}
step = {STEP}
start = "levitated"
coupling = "{coupling}"
{swap}
[parameters.actuator]
linear = true
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = {PULSE[2]}
amplitude = {PULSE[4]}
duration = {PULSE[3]}
"""
    )
    return p


def run_ours(path: Path) -> tuple[float, dict]:
    cfg = read_run(path)
    cfg.log_variables = {"rotor": ["y_*"]}
    sim = load(cfg, extensions=amb_extensions())
    rec = MemoryRecorder()
    try:
        # timed without observers; a second, recorded run gives the final values
        t0 = time.perf_counter()
        res = sim.run([])
        wall = time.perf_counter() - t0
    finally:
        sim.system.close()
    assert res.status == "ok", res.message
    sim = load(cfg, extensions=amb_extensions())
    try:
        sim.run([rec])
    finally:
        sim.system.close()
    return wall, {(i, v): rec[i][v][-1] for i, v in SENSORS}


def measure(name: str, paths: dict, n: int, repeat: int) -> dict:
    """Best wall time of ``repeat`` runs of one master, and its final sensor readings."""
    if name == "ours (jacobi, native FMI 2.0)":
        fn = lambda: run_ours(Path(paths["jacobi-fmi2"]))  # noqa: E731
    elif name.startswith("ours"):
        fn = lambda: run_ours(Path(paths["jacobi" if "jacobi" in name else "gauss-seidel"]))  # noqa: E731
    elif name == "ecos":
        fn = lambda: (lambda o: (o["wall"], o["final"]))(run_ecos(paths["ssp"], STEP, n, [], PULSE, final=SENSORS))  # noqa: E731
    else:
        fn = lambda: (lambda o: (o["wall"], o["final"]))(run_libcosim(paths["ssp"], STEP, n, [], PULSE, final=SENSORS))  # noqa: E731
    best, final = None, None
    for _ in range(repeat):
        wall, final = fn()
        best = wall if best is None else min(best, wall)
    return {"wall": best, "final": {f"{i}.{v}": x for (i, v), x in final.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per master; the best is reported")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our FMUs")
    ap.add_argument("--native", action="store_true", help="our native (C) FMUs, of the --fmi version, in every master")
    ap.add_argument("--worker", help=argparse.SUPPRESS)  # internal: measure one master
    ap.add_argument("--paths", help=argparse.SUPPRESS)
    ap.add_argument("--cores", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    n = int(round(STOP / STEP))
    if a.worker:
        if a.cores:
            os.sched_setaffinity(0, set(range(a.cores)))
        print(json.dumps(measure(a.worker, json.loads(a.paths), n, a.repeat)))
        return
    m = machine(SHIPPED)
    ensure(m, fmi=a.fmi)  # built outside the timing, in the FMU cache
    if a.native:
        ensure(m, ["AmbRotor", "AmbActuator", "AmbController"], fmi=a.fmi, native=True)
    fmus = cache_dir(m, a.fmi, a.native)
    ncpu = len(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        paths = {
            "jacobi": str(run_file(tmp, "jacobi", fmus, a.fmi, a.native)),
            "gauss-seidel": str(run_file(tmp, "gauss-seidel", fmus, a.fmi, a.native)),
            "ssp": str(tmp / "hammer.ssp"),
        }
        export_ssp(paths["jacobi"], paths["ssp"], extensions=amb_extensions())
        if a.native and a.fmi == 3:  # the same run with the native FMI 2.0 builds, side by side
            ensure(m, ["AmbRotor", "AmbActuator", "AmbController"], native=True)
            paths["jacobi-fmi2"] = str(run_file(tmp, "jacobi", fmus, 2, True, "jacobi-fmi2"))
        # each master in a fresh process; the third-party masters step their FMUs on a thread pool,
        # so they are measured on all cores and on one (Python FMUs serialize on the GIL)
        variants = [("ours (jacobi)", 0), ("ours (gauss-seidel)", 0), ("ecos", 0), ("ecos", 1)]
        if a.fmi == 2:  # libcosimpy 0.0.6 loads FMI 2.0 only
            variants += [("libcosim", 0), ("libcosim", 1)]
        if "jacobi-fmi2" in paths:
            variants.insert(1, ("ours (jacobi, native FMI 2.0)", 0))
        res = {}
        for _ in range(a.repeat):  # interleaved: machine noise spreads over all masters
            for name, cores in variants:
                label = (
                    name
                    if name.startswith("ours")
                    else f"{name} ({cores or ncpu} core{'s' if (cores or ncpu) > 1 else ''})"
                )
                r = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--worker",
                        name,
                        "--paths",
                        json.dumps(paths),
                        "--cores",
                        str(cores),
                        "--repeat",
                        "1",
                    ],
                    capture_output=True,
                    text=True,
                )
                if r.returncode != 0:
                    raise SystemExit(f"{label} failed:\n{r.stderr[-2000:]}")
                m = json.loads(r.stdout.strip().splitlines()[-1])
                if label not in res or m["wall"] < res[label]["wall"]:
                    res[label] = m
    ref = res["ours (jacobi)"]["final"]
    scale = max(abs(v) for v in ref.values())
    print(
        f"hammer system (linear actuator), {'native ' if a.native else ''}FMI {a.fmi}.0 FMUs: {STOP} s simulated, {n} steps of {STEP * 1e6:.0f} us, "
        f"best of {a.repeat}, no logging, each in a fresh process"
    )
    print(f"{'master':<32}{'wall [s]':>10}{'us/step':>10}{'real-time factor':>18}{'final y vs ours (jacobi)':>27}")
    for name, r in res.items():
        dev = max(abs(r["final"][k] - ref[k]) for k in ref) / scale
        print(f"{name:<32}{r['wall']:>10.3f}{r['wall'] / n * 1e6:>10.1f}{STOP / r['wall']:>18.3f}{dev:>27.1e}")
    ours = res["ours (jacobi)"]["wall"]
    if "ours (jacobi, native FMI 2.0)" in res:
        print(
            f"ratio ours (jacobi) FMI 3.0 / FMI 2.0, native: {ours / res['ours (jacobi, native FMI 2.0)']['wall']:.2f}"
        )
    others = {k: v["wall"] for k, v in res.items() if not k.startswith("ours")}
    fastest = min(others, key=others.get)
    for k, w in others.items():
        print(f"ratio ours (jacobi) / {k}: {ours / w:.2f}")
    print(
        f"ours (jacobi) is {'within' if ours <= 1.5 * others[fastest] else 'NOT within'} 1.5x of the fastest "
        f"third-party run ({fastest}: {ours / others[fastest]:.2f}x)"
    )


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
