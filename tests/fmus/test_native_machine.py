"""Native (C) builds of the Lantto machine's FMUs (rotor, actuator, Eq 34 controller, compensator),
FMI 2.0 and 3.0: twins of the pythonfmu FMUs in the shipped runs (within 1e-9 of each port's peak),
the FMI 3.0 builds twins of the FMI 2.0 ones (within 1e-12), valid, free of Python, with the ports,
units, parameters and value references of their pythonfmu (pythonfmu3) twins, rebuildable from
their sources/, steppable by a plain C host, failing the way their twins fail."""

import re
import shutil
import subprocess
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from amb_cosim import models
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, LINK_LIBM, cli
from twins import port_peaks

MACHINE_FMUS = ("AmbRotor", "AmbActuator", "AmbController", "AmbCompensator")
HOST = Path(__file__).resolve().parents[1] / "c_host" / "host.c"
CH = ("1x", "2x", "1y", "2y")


def native_fmus(fmi: int) -> Path:
    """The folder of the Lantto machine's native FMI ``fmi`` FMUs in the session cache."""
    from amb_cosim.fmus.packaging.bundle import cache_dir
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    m = models.machine(LANTTO)
    ensure(m, list(MACHINE_FMUS), fmi=fmi, native=True)
    return cache_dir(m, fmi, native=True)


@pytest.fixture(scope="module")
def native_dir(fmu_cache):
    return native_fmus(2)


@pytest.fixture(scope="module")
def native3_dir(fmu_cache):
    return native_fmus(3)


def assert_twins(a_path, b_path, rel=1e-9):
    """Every logged signal of two recordings within ``rel`` of its port's peak; returns the worst ratio."""
    sa, sb = read_signals(a_path), read_signals(b_path)
    assert sa.keys() == sb.keys()
    worst = 0.0
    for topic in sa:
        assert sa[topic].keys() == sb[topic].keys()
        np.testing.assert_array_equal(sa[topic]["t"], sb[topic]["t"])
        peaks = port_peaks(sa[topic])
        for k, v in sa[topic].items():
            if k == "t":
                continue
            scale = max(peaks[k.rsplit("_", 1)[0]], 1e-300)
            err = float(np.max(np.abs(v - sb[topic][k]))) / scale
            assert err <= rel, (topic, k, err)
            worst = max(worst, err)
    return worst


def run_both(tmp_path, run_file, *extra, code: int = 0, first=(), second=("--native",)):
    """The run with the options ``first`` and with ``second`` (default: pythonfmu, native); the two
    recordings. Both must end with exit ``code``."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    for out, opts in ((a, first), (b, second)):
        r = cli("run", str(run_file), "-o", str(out), "-q", *opts, *extra)
        assert r.returncode == code, r.stderr
    return a, b


@pytest.mark.slow
@pytest.mark.parametrize("run,code", [("hammer.toml", 0), ("fig33_large.toml", 1)])
def test_native_system_equals_the_pythonfmu_system(tmp_path, native_dir, run, code):
    """The shipped hammer (nonlinear actuator, 0.3 s at 10 us) and Fig 33's large impulse (75 V,
    +50 % gain, constant inductance: voltage saturation, retainer contact simulated at 5e7 N/m,
    the run stopped where the rotor reaches the stator: exit 1) with every FMU native and with
    every FMU pythonfmu: every logged signal within 1e-9 of its port's peak, the same stop; the
    rotor moved (a peak above 100 um) and the run saturated, so the comparison is not of rest states."""
    a, b = run_both(tmp_path, LANTTO / run, code=code)
    assert_twins(a, b)
    s = read_signals(b)
    assert np.max(np.abs(s["/rotor"]["y_1x"])) > 1e-4
    assert np.max(s["/actuator"]["sat_1x"]) == 1.0


def short_runup(folder: Path) -> Path:
    """The shipped compensated run-up (800 g mm in planes 1 and 3, 50 us, speed-dependent
    gyroscopics on a 0.5 rad/s grid, the adaptive compensator updating every 0.1 s) over its
    stretch 90 -> 130 Hz in 1 s instead of 0 -> 540 Hz in 30 s: the speed crosses about 500 cells
    of the gyroscopic grid and the compensator's 100 Hz band edge, and the compensator adapts ten
    times. Written into ``folder``; returns its path."""
    run = tomllib.loads((LANTTO / "runup_comp.toml").read_text())
    run["system"] = (LANTTO / "system_unbalance.ssd").as_posix()
    run["stop_time"] = 1.0
    [ramp] = run["events"]
    assert ramp["kind"] == "ramp" and ramp["target"] == "rotor.Omega" and ramp["duration"] == 30.0
    ramp.update({"from": 2 * np.pi * 90.0, "value": 2 * np.pi * 130.0, "duration": 1.0})
    del run["output"]
    (folder / "runup_short.toml").write_text(tomli_w.dumps(run))
    return folder / "runup_short.toml"


@pytest.mark.slow
def test_native_runup_with_the_compensator_equals_the_pythonfmu_one(tmp_path, native_dir):
    """The compensated run-up (:func:`short_runup`): every logged signal of the all-native system
    within 1e-9 of its port's peak of the pythonfmu system's."""
    a, b = run_both(tmp_path, short_runup(tmp_path))
    assert_twins(a, b)
    s = read_signals(b)["/compensator"]
    assert np.max(np.abs(s["uS_re_1x"])) > 0  # the compensator adapted
    speed = s["speed"]  # (measured from the phase rate: 0 until the first measurement)
    assert speed[-1] == pytest.approx(130.0, rel=1e-2) and 95.0 < speed[speed.size // 4] < 105.0, speed


@pytest.mark.parametrize("fmi", [2, 3])
def test_native_fmus_are_valid_and_have_the_ports_of_their_twins(fmu_cache, tmp_path, fmi):
    """fmpy validates each; it declares the FMI version it was built for; variables (name,
    causality, kind, unit, value reference, start, variability) and direct feedthrough equal the
    pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) twin's, the GUID or instantiation token differs;
    the binary needs no libpython; the FMU carries its sources (the frame and its FMI version's
    shell), build description and the machine data (for the analysis)."""
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu

    from amb_cosim.fmus.packaging.bundle import cache_dir, carried_data
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    native_dir = native_fmus(fmi)
    m = models.machine(LANTTO)
    ensure(m, list(MACHINE_FMUS), fmi=fmi)
    twins = cache_dir(m, fmi)
    folder = "linux64" if fmi == 2 else "x86_64-linux"
    for ident in MACHINE_FMUS:
        fmu = native_dir / f"{ident}.fmu"
        assert validate_fmu(str(fmu)) == [], ident
        a, b = read_model_description(str(twins / f"{ident}.fmu")), read_model_description(str(fmu))
        assert a.fmiVersion == b.fmiVersion == f"{fmi}.0"
        assert a.guid != b.guid and a.coSimulation.modelIdentifier == b.coSimulation.modelIdentifier
        assert str(b.coSimulation.needsExecutionTool).lower() == "false"
        va = [(v.name, v.causality, v.type, v.unit, v.valueReference, v.start, v.variability) for v in a.modelVariables]
        vb = [(v.name, v.causality, v.type, v.unit, v.valueReference, v.start, v.variability) for v in b.modelVariables]
        assert va == vb, ident
        assert [(o.variable.name, sorted(d.name for d in o.dependencies)) for o in a.outputs] == [
            (o.variable.name, sorted(d.name for d in o.dependencies)) for o in b.outputs
        ]
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            shell = f"sources/fmi{fmi}_shell.c"
            assert {
                shell,
                "sources/frame.c",
                "sources/linalg.c",
                "sources/model.h",
                "sources/buildDescription.xml",
            } <= names
            assert f"sources/fmi{5 - fmi}_shell.c" not in names
            z.extract(f"binaries/{folder}/{ident}.so", tmp_path)
        deps = subprocess.run(
            ["ldd", str(tmp_path / f"binaries/{folder}/{ident}.so")], capture_output=True, text=True, check=True
        ).stdout
        assert "python" not in deps.lower() and "libc.so" in deps, deps
    assert carried_data(native_dir / "AmbRotor.fmu", "rotor")["M"][0] == pytest.approx(79.6)


def test_every_shipped_machine_builds_valid_native_fmi3_fmus(tmp_path, fmu_cache):
    """`amb-cosim build --native --fmi 3` for every shipped machine that has native builds (the
    Lantto machine's four, the benchmark machines' design controllers): fmpy validates every FMU,
    each is FMI 3.0, needs no execution tool and carries the FMI 3.0 shell only."""
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu

    from amb_cosim.fmus.packaging.bundle import available

    built = 0
    for folder in sorted(d for d in models.DATA.iterdir() if (d / "machine.toml").is_file()):
        if not available(models.machine(folder), native=True):
            continue
        dest = tmp_path / folder.name
        r = cli("build", "--machine", str(folder), "--native", "--fmi", "3", "--dest", str(dest))
        assert r.returncode == 0, (folder.name, r.stderr)
        for fmu in sorted(dest.glob("*.fmu")):
            assert validate_fmu(str(fmu)) == [], fmu
            md = read_model_description(str(fmu))
            assert md.fmiVersion == "3.0" and str(md.coSimulation.needsExecutionTool).lower() == "false", fmu
            with zipfile.ZipFile(fmu) as z:
                assert "sources/fmi3_shell.c" in z.namelist() and "sources/fmi2_shell.c" not in z.namelist()
            built += 1
    assert built >= 7  # 4 Lantto FMUs + 3 design controllers


@pytest.mark.slow
@pytest.mark.parametrize("run,code", [("hammer.toml", 0), ("fig33_large.toml", 1), ("runup_comp.toml", 0)])
def test_native_fmi3_system_equals_the_fmi2_one(tmp_path, native_dir, native3_dir, run, code):
    """The shipped hammer, Fig 33's large impulse (ending at the stator contact: exit 1) and the
    compensated run-up (:func:`short_runup`) with every FMU native, FMI 3.0 against FMI 2.0: every
    logged signal within 1e-12 of its port's peak, the same stop."""
    path = short_runup(tmp_path) if run == "runup_comp.toml" else LANTTO / run
    a, b = run_both(tmp_path, path, code=code, first=("--native",), second=("--native", "--fmi", "3"))
    assert assert_twins(a, b, rel=1e-12) <= 1e-12
    assert np.max(np.abs(read_signals(b)["/rotor"]["y_1x"])) > 1e-5


def test_the_compiled_loop_runs_native_fmi3_fmus(tmp_path, native3_dir, run_file):
    """A short hammer of native FMI 3.0 FMUs steps in the compiled loop (the summary says so) and
    saturates the actuator like the FMI 2.0 build."""
    f = run_file(
        'stop_time = 0.02\nstep = 1e-5\nstart = "levitated"\n[parameters.actuator]\nlinear = false\n'
        '[[events]]\nkind = "impulse"\ntarget = "rotor.Fd_1x"\ntime = 0.005\namplitude = 2500.0\nduration = 1e-3\n'
    )
    r = cli("run", str(f), "-o", str(tmp_path / "h.mcap"), "--native", "--fmi", "3")
    assert r.returncode == 0, r.stderr
    assert re.search(r"^stepping loop\s+compiled", r.stdout, re.M), r.stdout
    assert np.max(read_signals(tmp_path / "h.mcap")["/actuator"]["sat_1x"]) == 1.0


#: a constant value per unit for the C host's inputs (within each port's range, away from zero)
HOST_INPUTS = {"m": 2e-5, "m/s": 1e-3, "A": 0.3, "N": 40.0, "V": 5.0, "rad/s": 100.0, "rad": 0.1}


def host_program(tmp_path, libm: bool) -> Path:
    """The plain C host (tests/c_host/host.c) compiled with cc; ``libm``: linked with the C math library."""
    exe = tmp_path / ("host_m" if libm else "host")
    if not exe.is_file():
        extra = ["-Wl,--no-as-needed", "-lm"] if libm else []
        subprocess.run(["cc", "-std=c99", "-O2", str(HOST), "-o", str(exe), "-ldl", *extra], check=True)
    return exe


def host_run(
    exe: Path, fmi: int, lib: Path, token: str, h: float, steps: int, inputs: dict, outputs: list
) -> np.ndarray:
    """The host's outputs (one row per communication point) with ``inputs`` {vr: value} held."""
    r = subprocess.run(
        [
            str(exe),
            str(fmi),
            str(lib),
            token,
            repr(h),
            str(steps),
            ",".join(f"{vr}={v!r}" for vr, v in inputs.items()) or "-",
            ",".join(str(vr) for vr in outputs),
        ],
        capture_output=True,
        text=True,
        check=False,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert r.returncode == 0, (lib, r.returncode, r.stderr)
    return np.array([[float(x) for x in line.split()] for line in r.stdout.splitlines()])


def every_native_fmu(fmi: int, tmp_path) -> list[tuple[Path, float]]:
    """(FMU, a step it takes [s]) of every native FMU of the shipped machines, FMI ``fmi``: the
    Lantto machine's four (0.1 ms) and the benchmark machines' design controllers (their sample
    period)."""
    from amb_cosim.fmus.packaging.export_controller import carried_design, export_design_file

    out = [(native_fmus(fmi) / f"{ident}.fmu", 1e-4) for ident in MACHINE_FMUS]
    for name in ("wie_bernstein", "msd", "ackermann"):
        design = models.machine(models.DATA / name).files["design"]
        fmu = export_design_file(design, tmp_path / f"{name.title().replace('_', '')}{fmi}.fmu", fmi=fmi, native=True)
        out.append((fmu, carried_design(fmu)["dt"]))
    return out


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_plain_c_host_steps_every_native_fmu_and_its_rebuild(tmp_path, fmu_cache, fmi):
    """A C program (no Python, not linked with the math library) dlopens each native FMU of the
    shipped machines, holds every input at a constant for 40 steps and prints every output: the
    same values fmpy's own master gives for the same FMU and inputs (1e-12 of each output's peak);
    the FMU unzipped without its binary and rebuilt from sources/ with fmpy's build_platform_binary
    defaults, loaded by the same host linked with libm (fmpy's CMake project links no library,
    the build description names libm), gives the same outputs."""
    from fmpy import simulate_fmu
    from fmpy.build import build_platform_binary
    from fmpy.model_description import read_model_description

    folder = "linux64" if fmi == 2 else "x86_64-linux"
    steps = 40
    for fmu, h in every_native_fmu(fmi, tmp_path):
        md = read_model_description(str(fmu))
        ident = md.coSimulation.modelIdentifier
        token = md.guid if fmi == 2 else md.instantiationToken
        reals = [v for v in md.modelVariables if v.type in ("Real", "Float64")]
        inputs = {v.valueReference: HOST_INPUTS.get(v.unit, 0.01) for v in reals if v.causality == "input"}
        outs = [v for v in reals if v.causality == "output"]
        unz = tmp_path / f"{ident}{fmi}"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unz)
        lib = unz / "binaries" / folder / f"{ident}.so"
        got = host_run(
            host_program(tmp_path, False), fmi, lib, token, h, steps, inputs, [v.valueReference for v in outs]
        )
        res = simulate_fmu(
            str(fmu),
            step_size=h,
            output_interval=h,
            stop_time=steps * h,
            output=[v.name for v in outs],
            start_values={v.name: inputs[v.valueReference] for v in reals if v.valueReference in inputs},
        )
        want = np.column_stack([res[v.name] for v in outs])
        assert got.shape == want.shape == (steps + 1, len(outs)), (ident, got.shape, want.shape)
        peak = np.maximum(np.max(np.abs(want), axis=0), 1e-300)
        assert np.max(np.abs(got - want) / peak) <= 1e-12, ident
        assert np.any(np.abs(np.diff(want, axis=0)) > 0) or np.any(want != 0), ident  # not all at rest
        shutil.rmtree(unz / "binaries")
        (tmp_path / f"cmake_{ident}{fmi}").mkdir()
        build_platform_binary(unz, build_dir=tmp_path / f"cmake_{ident}{fmi}")
        again = host_run(
            host_program(tmp_path, True), fmi, lib, token, h, steps, inputs, [v.valueReference for v in outs]
        )
        assert np.max(np.abs(again - got) / peak) <= 1e-12, ident


def test_native_fmus_fail_like_their_twins(tmp_path, native_dir, run_file):
    """A bad actuator parameter and an unknown controller design (a String parameter): the native
    run, FMI 2.0 and 3.0, fails at initialization with the twin's reason, one line, exit 3."""
    for body, reason in (
        ("[parameters.actuator]\nlinear = false\ni_bias = 20.0\n", "i_bias must lie in (0, i_max = 10.0), got 20"),
        ('[parameters.controller]\ndesign = "nope"\n', "unknown controller design"),
    ):
        f = run_file("stop_time = 0.001\nstep = 1e-5\n" + body)
        for extra in ((), ("--native",), ("--native", "--fmi", "3")):
            r = cli("run", str(f), "-o", str(tmp_path / "x.mcap"), "-q", *extra)
            assert r.returncode == 3 and reason in r.stderr and "Traceback" not in r.stderr, (extra, r.stderr)


def test_a_native_rotor_rebuilt_from_its_sources_gives_the_same_run(tmp_path, native_dir):
    """The native rotor unzipped without its binary and rebuilt from sources/ with fmpy's
    build_platform_binary (CMake), swapped into a short hammer run: the same signals as the
    shipped build's to 1e-12 of their peaks."""
    from fmpy.build import build_platform_binary

    unz = tmp_path / "rotor"
    with zipfile.ZipFile(native_dir / "AmbRotor.fmu") as z:
        z.extractall(unz)
    shutil.rmtree(unz / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unz, build_dir=tmp_path / "cmake", cmake_options=LINK_LIBM)
    rebuilt = tmp_path / "AmbRotor.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", unz)
    shutil.move(str(rebuilt.with_suffix(".zip")), rebuilt)
    run = tmp_path / "short.toml"
    run.write_text(
        f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = 0.03\nstep = 1e-5\nstart = "levitated"\n'
        "[parameters.actuator]\nlinear = false\n"
        '[[events]]\nkind = "impulse"\ntarget = "rotor.Fd_1x"\ntime = 0.005\namplitude = 2500.0\nduration = 1e-3\n'
    )
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    for out, fmu in ((a, native_dir / "AmbRotor.fmu"), (b, rebuilt)):
        r = cli("run", str(run), "-o", str(out), "-q", "--swap", f"rotor={fmu}")
        assert r.returncode == 0, r.stderr
    assert_twins(a, b, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("master", ["libcosim", "ecos"])
def test_native_system_in_third_party_masters(tmp_path, native_dir, master):
    """The hammer system (nonlinear actuator, Jacobi coupling) exported with the native FMUs
    (`export-ssp --native`) runs in libcosim and in ecos: the sensor signals equal ours (Jacobi,
    the same native FMUs) within 1e-9 of their peak over 3000 steps."""
    from conftest import PULSE, hammer_toml, simulate
    from other_masters import run_ecos, run_libcosim

    run = tmp_path / "jacobi.toml"
    run.write_text("native = true\n" + hammer_toml(stop=0.03, linear=False, coupling="jacobi", log={"rotor": ["y_*"]}))
    ssp = tmp_path / "native.ssp"
    r = cli("export-ssp", str(run), "-o", str(ssp), "--native")
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(ssp) as z:
        assert "sources/rotor.c" in zipfile.ZipFile(z.open("resources/AmbRotor.fmu")).namelist()
    res, ours = simulate(run)
    assert res.status == "ok"
    n = 3000
    out = (run_libcosim if master == "libcosim" else run_ecos)(ssp, 1e-5, n, [("rotor", f"y_{c}") for c in CH], PULSE)
    peak = max(np.max(np.abs(ours["rotor"][f"y_{c}"])) for c in CH)
    assert peak > 50e-6
    dev = max(np.max(np.abs(out[("rotor", f"y_{c}")] - ours["rotor"][f"y_{c}"][1 : n + 1])) for c in CH) / peak
    assert dev < 1e-9, dev
