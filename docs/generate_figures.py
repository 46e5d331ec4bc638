"""Run the tutorial's commands and keep what they print and draw, for the documentation to include
(``docs/generated/``): figures and outputs of a run are never typed into a page.

Runs, from the checkout's root with the installed ``amb-cosim``: the hammer run and its plot,
the loop analysis, a controller design exported and swapped in, the gain sweep, the limit-cycle
gains of the saturation page's actuator models, the validation report; with
``--speed`` also the speed benchmarks (several minutes), whose tables the Speed page includes,
with ``--tuning`` the robust tuning of the tuning page (half an hour).
Paths of this checkout are printed relative to it. Usage::

    python docs/generate_figures.py [--speed] [--tuning [FOLDER]]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
OUT = DOCS / "generated"
EXE = Path(sys.executable).with_name("amb-cosim")

DESIGN = '''"""The Eq 34 controller of Lantto (1999) as a python-control object: y [m] -> i_ref [A]."""
from amb_cosim import models
from amb_cosim.components.controllers.position import ControllerDesign


def design():
    lantto = models.machine(models.SHIPPED)
    eq34 = ControllerDesign.from_dict("eq34", lantto.load("controllers")["eq34"])
    return -eq34.to_control()  # negative feedback: the minus is the controller's own
'''

#: the speed benchmarks the Speed page includes: (output name, script and arguments)
BENCHMARKS = (
    ("speed_native", ["benchmarks/native_speed.py", "--repeat", "3"]),
    ("speed_masters", ["benchmarks/masters_speed.py", "--repeat", "3"]),
    ("speed_recording", ["benchmarks/recording_speed.py", "--repeat", "3"]),
    ("speed_logging", ["benchmarks/recording_cost.py", "--repeat", "5"]),
    ("speed_live", ["benchmarks/live_view_cost.py", "--repeat", "3"]),
    ("speed_sweep", ["benchmarks/sweep_speed.py"]),
    ("speed_tuning", ["benchmarks/tuning_speed.py", "--repeat", "3"]),
    ("speed_pacing", ["benchmarks/pacing_accuracy.py", "--repeat", "2"]),
    ("speed_sustained", ["benchmarks/sustained_load.py", "--stop", "10"]),
)


def run(name: str, args: list[str], cwd: Path, program: list[str] | None = None) -> str:
    """Run one command, keep its stdout as ``generated/<name>.txt`` (checkout paths made relative)."""
    cmd = (program or [str(EXE)]) + args
    print(f"$ {' '.join(args)}", file=sys.stderr, flush=True)
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr}")
    text = r.stdout.replace(f"{ROOT}/", "").replace(str(cwd) + "/", "")
    (OUT / f"{name}.txt").write_text(text)
    return text


def tutorial() -> None:
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)  # the commands run here, as a user's working folder
        hammer = str(ROOT / "models" / "lantto" / "hammer.toml")
        run("hammer_run", ["run", hammer, "-q"], work)
        run("hammer_plot", ["plot", "hammer.mcap"], work)
        shutil.copy2(work / "hammer.png", DOCS / "hammer.png")
        run("hammer_info", ["info", "hammer.mcap"], work)
        run("analyze", ["analyze", hammer, "-o", "analysis"], work)
        for f in ("nyquist_0Hz.png", "sensitivity.png", "campbell.png"):
            shutil.copy2(work / "analysis" / f, OUT / f"analyze_{f}")
        (work / "design.py").write_text(DESIGN)
        (OUT / "design.py").write_text(DESIGN)
        channels = ["1x", "2x", "1y", "2y"]
        export = ["export-controller", "design.py", "-o", "MyController.fmu", "--Ts", "1e-5"]
        export += ["--inputs", ",".join(f"y_{c}" for c in channels)]
        export += ["--outputs", ",".join(f"i_ref_{c}" for c in channels), "--input-unit", "m", "--output-unit", "A"]
        run("export_controller", export, work)
        swapped = ["run", hammer, "--swap", "controller=MyController.fmu", "--start", "settle", "-o", "swapped.mcap"]
        run("swapped_run", [*swapped, "-q"], work)
        run("sweep", ["sweep", str(ROOT / "models" / "lantto" / "sweeps" / "gain.toml"), "-o", "gain", "-q"], work)
        shutil.copy2(work / "gain" / "stability_map.png", OUT / "sweep_stability_map.png")


def validation() -> None:
    """The validation report (every row of every document, co-simulations included)."""
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        run("validate", ["validate", "-q", "-o", "validation"], work)
        page = (work / "validation" / "validation.md").read_text()
        # the report's figures beside the page that includes it (docs/explanation/validation.md)
        shutil.rmtree(OUT / "validation", ignore_errors=True)
        shutil.copytree(work / "validation" / "figures", OUT / "validation")
        (OUT / "validation_report.txt").write_text(page.replace("](figures/", "](../generated/validation/"))


#: the actuator models of the saturation page's table: (label, changes to the machine's actuator)
ACTUATORS = (
    ("falling L(i) (default)", {}),
    ("L(i) + eddy lag 2.5 / 5 / 6 deg at 100 Hz", None),
    ("L(i) + eddy lag 6.5 deg at 100 Hz", {"eddy_lag_deg": 6.5}),
    ("L(i) + eddy lag 7.5 deg", {"eddy_lag_deg": 7.5}),
    ("constant 42 mH (Table C2 nominal)", {"variable_inductance": False}),
    ("constant 39.1 mH (Eq 4's 177 Hz)", {"variable_inductance": False, "L": 0.0391}),
)


def limit_cycles() -> None:
    """The describing function's limit-cycle gain at 75 V for each actuator of the saturation page."""
    import dataclasses

    from amb_cosim.components.analysis.large_signal import limit_cycle_search
    from amb_cosim.models import SHIPPED
    from amb_cosim.orchestrator.amb.analysis.analyze import loop_from_run
    from amb_cosim.orchestrator.amb.analysis.describe import SEARCH_AMPS, SEARCH_FREQS

    loop, _, _ = loop_from_run(SHIPPED / "hammer.toml")
    p = loop.actuator

    def gain(changes: dict, sensor_error: float) -> str:
        found = limit_cycle_search(
            dataclasses.replace(p, **changes), loop, 75.0, SEARCH_FREQS, SEARCH_AMPS * p.i_max, sensor_error
        )
        return f"{found['limit_cycle_gain']:.2f} ({found['at_frequency_hz']:.0f} Hz, {found['at_amplitude_a']:.1f} A)"

    lines = ["| actuator | nominal sensors (the co-simulated machine) | 10 % sensor error (Lantto's Fig 29, 32) |"]
    lines.append("|---|---|---|")
    for label, changes in ACTUATORS:
        if changes is None:  # three lags in one row
            cells = [
                " / ".join(gain({"eddy_lag_deg": lag}, e).split(" (")[0] for lag in (2.5, 5.0, 6.0)) for e in (0.0, 0.1)
            ]
        else:
            cells = [gain(changes, e) for e in (0.0, 0.1)]
        lines.append(f"| {label} | {cells[0]} | {cells[1]} |")
    (OUT / "limit_cycle_models.txt").write_text("\n".join(lines) + "\n")


def tuning(folder: Path | None = None) -> None:
    """The robust tuning of Eq 34 over the Fig A4 set (about half an hour on two cores); its report
    and pictures beside the page that includes them. ``folder``: the tuning's results folder (a
    re-run resumes there from the journal)."""
    with tempfile.TemporaryDirectory() as d:
        work = Path(folder) if folder else Path(d) / "tuning"
        run("tune", ["tune", "models/lantto/tuning/eq34.toml", "-q", "-o", str(work)], ROOT)
        shutil.rmtree(OUT / "tuning", ignore_errors=True)
        (OUT / "tuning").mkdir()
        for f in work.glob("*.png"):
            shutil.copy2(f, OUT / "tuning" / f.name)
        report = (work / "report.md").read_text().replace(f"{ROOT}/", "").replace(f"{work}/", "")
        (OUT / "tuning_report.txt").write_text(
            report.replace("](", "](../generated/tuning/").replace("# Tuning", "## Tuning", 1)
        )


def speed() -> None:
    for name, args in BENCHMARKS:
        run(name, args, ROOT, program=[sys.executable])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", action="store_true", help="also run the speed benchmarks (several minutes)")
    ap.add_argument(
        "--tuning",
        metavar="FOLDER",
        nargs="?",
        const="",
        help="also the robust tuning (half an hour; FOLDER: resume there)",
    )
    args = ap.parse_args()
    OUT.mkdir(exist_ok=True)
    tutorial()
    limit_cycles()
    validation()
    if args.tuning is not None:
        tuning(Path(args.tuning) if args.tuning else None)
    if args.speed:
        speed()


if __name__ == "__main__":
    main()
