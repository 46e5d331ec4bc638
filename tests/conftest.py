"""Shared fixtures: our FMUs are built once per test session into a temporary folder."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LANTTO = ROOT / "models" / "lantto"
SYSTEM = LANTTO / "system.ssd"
#: the short hammer of the tests: instance, variable, t_on [s], duration [s], amplitude [N]
PULSE = ("rotor", "Fd_1x", 0.005, 1e-3, 2500.0)


def hammer_toml(system: Path | str | None = SYSTEM, stop: float = 0.05, linear: bool | None = False,
                coupling: str = "gauss-seidel", start: str = "levitated", swap: dict | None = None,
                log: dict | None = None) -> str:
    """Run-file text of the short hammer test (10 us steps, PULSE), optionally without ``system``."""
    lines = [f'system = "{Path(system).as_posix()}"'] if system is not None else []
    lines += [f"stop_time = {stop}", "step = 1e-5", f'start = "{start}"', f'coupling = "{coupling}"']
    if swap:
        lines += ["[swap]"] + [f'{k} = "{Path(v).as_posix()}"' for k, v in swap.items()]
    if linear is not None:
        lines += ["[parameters.actuator]", f"linear = {str(linear).lower()}"]
    inst, var, t_on, dur, amp = PULSE
    lines += ["[[events]]", 'kind = "impulse"', f'target = "{inst}.{var}"', f"time = {t_on}",
              f"amplitude = {amp}", f"duration = {dur}"]
    if log:
        lines += ["[log.variables]"] + [f"{k} = {json.dumps(v)}" for k, v in log.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    from fmus.build import build
    d = tmp_path_factory.mktemp("fmus")
    build(d)
    os.environ["AMB_COSIM_FMU_DIR"] = str(d)
    return d


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory) -> Path:
    """Our FMUs built for FMI 3.0 (pythonfmu3)."""
    from fmus.build import build
    d = tmp_path_factory.mktemp("fmus3")
    build(d, fmi=3)
    return d


@pytest.fixture
def run_file(tmp_path):
    """Write a run TOML next to a copy-free reference of the Lantto system; returns its path."""
    def make(body: str, name: str = "run.toml") -> Path:
        p = tmp_path / name
        p.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n' + body)
        return p
    return make


def simulate(run_path: Path, fmu_dir: Path):
    """Run a run file through the real FMUs, recording every logged signal in memory."""
    from orchestrator.recorder import MemoryRecorder
    from orchestrator.run import load
    from orchestrator.runfile import read_run
    sim = load(read_run(run_path), fmus=fmu_dir)
    rec = MemoryRecorder()
    try:
        res = sim.run([rec])
    finally:
        sim.system.close()
    return res, rec


def cli(*args: str, env_fmus: Path | None = None, env_fmus3: Path | None = None, cwd: Path | None = None):
    """Run the amb-cosim CLI in a subprocess (the way a user does)."""
    import subprocess
    env = dict(os.environ)
    if env_fmus is not None:
        env["AMB_COSIM_FMU_DIR"] = str(env_fmus)
    if env_fmus3 is not None:
        env["AMB_COSIM_FMU3_DIR"] = str(env_fmus3)
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True,
                          env=env, cwd=cwd or ROOT, timeout=900)
