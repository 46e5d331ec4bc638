"""Shared fixtures: our FMUs are built once per test session into a temporary FMU cache.

The tests import the installed package (``amb_cosim``), never the checkout: the checkout's
top-level folders are not importable under that name, and ``pythonpath`` lists only tests/.

The suite runs in parallel (pytest-xdist, ``-n auto`` in pyproject.toml). The FMU cache is one
folder for all workers of a session: the first process to need an FMU builds it while holding the
cache's lock on it, the others wait and use it. Every command a test runs without naming a folder
starts in a fresh folder of its own, so no two tests share an output file.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if os.environ.get("PYTEST_XDIST_WORKER"):
    # a pytest-xdist worker starts with its working folder first on sys.path and PYTHONPATH (for
    # the commands it runs): from the checkout, that puts the checkout there; the tests import
    # the installed package only
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT]
    _kept = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and Path(p).resolve() != ROOT]
    if _kept:
        os.environ["PYTHONPATH"] = os.pathsep.join(_kept)
    else:
        os.environ.pop("PYTHONPATH", None)

from amb_cosim.models import SHIPPED, machine  # noqa: E402

#: the shipped machine folder, as installed (the tests run what a user gets)
LANTTO = SHIPPED
SYSTEM = LANTTO / "system.ssd"
#: the short hammer of the tests: instance, variable, t_on [s], duration [s], amplitude [N]
PULSE = ("rotor", "Fd_1x", 0.005, 1e-3, 2500.0)
#: options for fmpy's build_platform_binary: a rebuild of our native FMUs links the C math library, as
#: their buildDescription.xml declares (fmpy's CMake project links no library of its own)
LINK_LIBM = {"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"}


def hammer_toml(
    system: Path | str | None = SYSTEM,
    stop: float = 0.05,
    linear: bool | None = False,
    coupling: str = "gauss-seidel",
    start: str = "levitated",
    swap: dict | None = None,
    log: dict | None = None,
) -> str:
    """Run-file text of the short hammer test (10 us steps, PULSE), optionally without ``system``."""
    lines = [f'system = "{Path(system).as_posix()}"'] if system is not None else []
    lines += [f"stop_time = {stop}", "step = 1e-5", f'start = "{start}"', f'coupling = "{coupling}"']
    if swap:
        lines += ["[swap]"] + [f'{k} = "{Path(v).as_posix()}"' for k, v in swap.items()]
    if linear is not None:
        lines += ["[parameters.actuator]", f"linear = {str(linear).lower()}"]
    inst, var, t_on, dur, amp = PULSE
    lines += [
        "[[events]]",
        'kind = "impulse"',
        f'target = "{inst}.{var}"',
        f"time = {t_on}",
        f"amplitude = {amp}",
        f"duration = {dur}",
    ]
    if log:
        lines += ["[log.variables]"] + [f"{k} = {json.dumps(v)}" for k, v in log.items()]
    return "\n".join(lines) + "\n"


def session_folder(tmp_path_factory, name: str) -> Path:
    """The folder ``name`` that every worker of this test session shares (created mode 0700)."""
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # (each worker's base folder lies in the session's)
    d = root / name
    d.mkdir(mode=0o700, exist_ok=True)
    return d


#: the folder under which :func:`cli` makes each command's own working folder
_SCRATCH: list[Path] = []


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """The session's FMU cache, fresh and shared by its workers ($AMB_COSIM_FMU_DIR, also seen by
    CLI subprocesses); set for every test, so none builds into the user's own cache."""
    d = session_folder(tmp_path_factory, "fmu_cache")
    os.environ["AMB_COSIM_FMU_DIR"] = str(d)
    _SCRATCH[:] = [tmp_path_factory.mktemp("cli")]
    return d


@pytest.fixture(scope="session")
def fmu_dir(fmu_cache) -> Path:
    """The folder of the shipped machine's FMI 2.0 FMUs in the session cache."""
    from amb_cosim.fmus.packaging.bundle import cache_dir
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    ensure(machine(SHIPPED))
    return cache_dir(machine(SHIPPED))


@pytest.fixture(scope="session")
def fmu3_dir(fmu_cache) -> Path:
    """Our FMUs built for FMI 3.0 (pythonfmu3)."""
    from amb_cosim.fmus.packaging.bundle import cache_dir
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    ensure(machine(SHIPPED), fmi=3)
    return cache_dir(machine(SHIPPED), fmi=3)


@pytest.fixture
def run_file(tmp_path):
    """Write a run TOML next to a copy-free reference of the Lantto system; returns its path."""

    def make(body: str, name: str = "run.toml") -> Path:
        p = tmp_path / name
        p.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n' + body)
        return p

    return make


def simulate(run_path: Path, fmu_dir: Path | None = None, fmi: int = 2, swap: dict | None = None):
    """Run a run file through the real FMUs (ours from the session cache), recording every
    logged signal in memory. ``fmu_dir`` only makes the caller depend on the cache fixture."""
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.config.runfile import read_run
    from amb_cosim.orchestrator.engine.observe.recorder import MemoryRecorder
    from amb_cosim.orchestrator.engine.run import load

    sim = load(read_run(run_path), swap=swap, extensions=amb_extensions(fmi))
    rec = MemoryRecorder()
    try:
        res = sim.run([rec])
    finally:
        sim.system.close()
    return res, rec


def cli(*args: str, cwd: Path | None = None, env: dict | None = None):
    """Run the installed ``amb-cosim`` command in a subprocess (the way a user does), by default
    from a fresh empty folder outside the checkout (what it writes there is its own)."""
    import subprocess
    import tempfile

    exe = Path(sys.executable).with_name("amb-cosim")
    cwd = cwd or Path(tempfile.mkdtemp(dir=_SCRATCH[0] if _SCRATCH else None))
    return subprocess.run(
        [str(exe), *args], capture_output=True, text=True, env={**os.environ, **(env or {})}, cwd=cwd, timeout=900
    )


def command(*args: str) -> tuple[int, str, str]:
    """Run an ``amb-cosim`` command in this process (``main``, the function behind the installed
    command): (exit code, stdout, stderr). For a test that runs a command many times on small
    inputs, where starting a process each time is most of the work; :func:`cli` runs it as a user does."""
    import contextlib
    import io

    from amb_cosim.orchestrator.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as e:  # argparse: usage errors (2), --help (0)
            code = e.code
    return int(code or 0), out.getvalue(), err.getvalue()


def build_python_fmu(source: str, module: str, dest: Path, model: str) -> Path:
    """Build the pythonfmu FMU ``<dest>/<model>.fmu`` from slave ``source`` (module name ``module``,
    unique per test FMU: pythonfmu imports it by that name into the host)."""
    from pythonfmu import FmuBuilder

    (dest / "src").mkdir(parents=True, exist_ok=True)
    script = dest / "src" / f"{module}.py"
    script.write_text(source)
    return Path(FmuBuilder.build_FMU(script, dest=dest / f"{model}.fmu"))


def with_our_fmus(ssd_text: str, fmu_dir: Path, folder: Path) -> str:
    """``ssd_text``, for an .ssd written into ``folder`` outside a machine folder (where there is
    no machine to build our FMUs for): the FMUs it names as ``resources/AmbX.fmu`` are copied
    from ``fmu_dir`` into ``folder/resources/`` (a system names only FMUs in its own folder)."""
    (folder / "resources").mkdir(parents=True, exist_ok=True)
    for name in set(re.findall(r'source="resources/(Amb\w+\.fmu)"', ssd_text)):
        shutil.copyfile(fmu_dir / name, folder / "resources" / name)
    return ssd_text


_EXIT_STATUS = [0]


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS[0] = int(exitstatus)


def pytest_unconfigure(config):
    """End the test process the way ``amb-cosim`` ends (orchestrator/cli/main.py ``entry``): the tests
    load pythonfmu FMUs into this process, and pythonfmu's native loader can corrupt the heap
    during interpreter finalization. Everything is reported by now; skip the finalization."""
    import atexit

    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_EXIT_STATUS[0])


def kill_paced_hammer(out: Path, cwd: Path, min_bytes: int, env: dict | None = None) -> int:
    """Run the shipped hammer test paced at 0.05 x real time (the 0.3 s run takes at least 6 s,
    however fast the machine: the recorded values are those of the unpaced run, bit for bit) and
    SIGKILL it once ``out`` holds more than ``min_bytes``: always mid-run. Returns its pid."""
    import signal
    import subprocess
    import time

    exe = Path(sys.executable).with_name("amb-cosim")
    p = subprocess.Popen(
        [str(exe), "run", str(LANTTO / "hammer.toml"), "-o", str(out), "-q", "--realtime", "0.05"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=cwd,
        env={**os.environ, **(env or {})},
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (out.is_file() and out.stat().st_size > min_bytes):
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    return p.pid
