"""Speed of three masters on the same system, FMUs and steps: ours, ecos (ecospy), libcosim (libcosimpy).

The hammer system with the linear actuator (Eq 34 controller, levitated start, 2.5 N s
pulse at the 1-end in x), 0.1 s at a 10 us macro step (10 000 steps), exported once with
``export-ssp`` and run:

* ours (jacobi)       : our orchestrator with ``coupling = "jacobi"``, the scheme of the other two;
* ours (gauss-seidel) : our default ordering (feedthrough resolved within a communication point);
* ecos, libcosim      : the exported .ssp, the pulse applied between steps through their APIs.

No run logs anything (our orchestrator has no observer; the others step between pulse edges
in one call). Prints wall time per step, the ratios, and the largest difference of the final
sensor readings against ours (jacobi). Usage:

    python benchmarks/masters_speed.py [--repeat 3] [--fmi 2|3]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from other_masters import run_ecos, run_libcosim  # noqa: E402

from orchestrator.export_ssp import export_ssp  # noqa: E402
from orchestrator.recorder import MemoryRecorder  # noqa: E402
from orchestrator.run import ensure_fmus, load  # noqa: E402
from orchestrator.runfile import read_run  # noqa: E402

STOP, STEP = 0.1, 1e-5
PULSE = ("rotor", "Fd_1x", 0.005, 1e-3, 2500.0)
SENSORS = [("rotor", f"y_{c}") for c in ("1x", "2x", "1y", "2y")]


def run_file(tmp: Path, coupling: str, fmus: Path, fmi: int) -> Path:
    swap = ""
    if fmi == 3:
        swap = "[swap]\n" + "".join(f'{n} = "{(fmus / f"{m}.fmu").as_posix()}"\n'
                                    for n, m in (("rotor", "AmbRotor"), ("actuator", "AmbActuator"),
                                                 ("controller", "AmbController")))
    p = tmp / f"{coupling}.toml"
    p.write_text(f"""system = "{(ROOT / 'models' / 'lantto' / 'system.ssd').as_posix()}"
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
""")
    return p


def run_ours(path: Path, fmus: Path) -> tuple[float, dict]:
    cfg = read_run(path)
    cfg.log_variables = {"rotor": ["y_*"]}
    sim = load(cfg, fmus=fmus)
    rec = MemoryRecorder()
    try:
        # timed without observers; a second, recorded run gives the final values
        t0 = time.perf_counter()
        res = sim.run([])
        wall = time.perf_counter() - t0
    finally:
        sim.system.close()
    assert res.status == "ok", res.message
    sim = load(cfg, fmus=fmus)
    try:
        sim.run([rec])
    finally:
        sim.system.close()
    return wall, {(i, v): rec[i][v][-1] for i, v in SENSORS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per master; the best is reported")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of our FMUs")
    a = ap.parse_args()
    fmus2 = ensure_fmus(ROOT / "build" / "fmus")
    fmus = fmus2
    if a.fmi == 3:
        from fmus.build import build, up_to_date
        fmus = ROOT / "build" / "fmus3"
        if not up_to_date(fmus, fmi=3):
            build(fmus, fmi=3)
    n = int(round(STOP / STEP))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        jac, gs = run_file(tmp, "jacobi", fmus, a.fmi), run_file(tmp, "gauss-seidel", fmus, a.fmi)
        ssp = tmp / "hammer.ssp"
        export_ssp(jac, ssp, fmus=fmus2)
        runs = {
            "ours (jacobi)": lambda: run_ours(jac, fmus2),
            "ours (gauss-seidel)": lambda: run_ours(gs, fmus2),
            "ecos": lambda: (lambda o: (o["wall"], o["final"]))(run_ecos(ssp, STEP, n, [], PULSE, final=SENSORS)),
        }
        if a.fmi == 2:      # libcosimpy 0.0.6 loads FMI 2.0 only
            runs["libcosim"] = lambda: (lambda o: (o["wall"], o["final"]))(run_libcosim(ssp, STEP, n, [], PULSE, final=SENSORS))
        res = {}
        for name, fn in runs.items():
            best = None
            for _ in range(a.repeat):
                wall, final = fn()
                best = wall if best is None else min(best, wall)
            res[name] = (best, final)
    ref = res["ours (jacobi)"][1]
    scale = max(abs(v) for v in ref.values())
    print(f"hammer system (linear actuator), FMI {a.fmi}.0 FMUs: {STOP} s simulated, {n} steps of {STEP * 1e6:.0f} us, "
          f"best of {a.repeat}, no logging")
    print(f"{'master':<22}{'wall [s]':>10}{'us/step':>10}{'real-time factor':>18}{'final y vs ours (jacobi)':>27}")
    for name, (wall, final) in res.items():
        dev = max(abs(final[k] - ref[k]) for k in ref) / scale
        print(f"{name:<22}{wall:>10.3f}{wall / n * 1e6:>10.1f}{STOP / wall:>18.3f}{dev:>27.1e}")
    ours = res["ours (jacobi)"][0]
    others = {k: v[0] for k, v in res.items() if not k.startswith("ours")}
    fastest = min(others, key=others.get)
    for k, w in others.items():
        print(f"ratio ours (jacobi) / {k}: {ours / w:.2f}")
    print(f"ours (jacobi) is {'within' if ours <= 1.5 * others[fastest] else 'NOT within'} 1.5x of the faster "
          f"third-party master ({fastest})")


if __name__ == "__main__":
    main()
