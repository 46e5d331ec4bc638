"""Native (C) builds of the Lantto machine's FMUs (rotor, actuator, Eq 34 controller, compensator):
twins of the pythonfmu FMUs in the shipped runs (within 1e-9 of each port's peak), valid, free of
Python, with the ports, units, parameters and value references of their twins, rebuildable from
their sources/, failing the way their twins fail."""

import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, LINK_LIBM, cli
from twins import port_peaks

MACHINE_FMUS = ("AmbRotor", "AmbActuator", "AmbController", "AmbCompensator")
CH = ("1x", "2x", "1y", "2y")


@pytest.fixture(scope="module")
def native_dir(fmu_cache):
    from amb_cosim.fmus.packaging.bundle import cache_dir
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    m = models.machine(LANTTO)
    ensure(m, list(MACHINE_FMUS), native=True)
    return cache_dir(m, native=True)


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


def run_both(tmp_path, run_file, *extra, code: int = 0):
    a, b = tmp_path / "py.mcap", tmp_path / "native.mcap"
    r = cli("run", str(run_file), "-o", str(a), "-q", *extra)
    assert r.returncode == code, r.stderr
    r = cli("run", str(run_file), "-o", str(b), "-q", "--native", *extra)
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


@pytest.mark.slow
def test_native_runup_with_the_compensator_equals_the_pythonfmu_one(tmp_path, native_dir):
    """The shipped compensated run-up (0-540 Hz in 30 s at 50 us, 800 g mm in planes 1 and 3,
    speed-dependent gyroscopics on a 0.5 rad/s grid, the adaptive compensator): every logged signal
    of the all-native system within 1e-9 of its port's peak of the pythonfmu system's."""
    a, b = run_both(tmp_path, LANTTO / "runup_comp.toml")
    assert_twins(a, b)
    s = read_signals(b)["/compensator"]
    assert np.max(np.abs(s["uS_re_1x"])) > 0  # the compensator adapted


def test_native_fmus_are_valid_and_have_the_ports_of_their_twins(native_dir, fmu_dir, tmp_path):
    """fmpy validates each; variables (name, causality, kind, unit, value reference, start) and
    direct feedthrough equal the pythonfmu twin's, the GUID differs; the binary needs no libpython;
    the FMU carries its sources, build description and the machine data (for the analysis)."""
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu

    from amb_cosim.fmus.packaging.bundle import carried_data

    for ident in MACHINE_FMUS:
        fmu = native_dir / f"{ident}.fmu"
        assert validate_fmu(str(fmu)) == [], ident
        a, b = read_model_description(str(fmu_dir / f"{ident}.fmu")), read_model_description(str(fmu))
        assert a.guid != b.guid and a.coSimulation.modelIdentifier == b.coSimulation.modelIdentifier
        va = [(v.name, v.causality, v.type, v.unit, v.valueReference, v.start, v.variability) for v in a.modelVariables]
        vb = [(v.name, v.causality, v.type, v.unit, v.valueReference, v.start, v.variability) for v in b.modelVariables]
        assert va == vb, ident
        assert [(o.variable.name, sorted(d.name for d in o.dependencies)) for o in a.outputs] == [
            (o.variable.name, sorted(d.name for d in o.dependencies)) for o in b.outputs
        ]
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            assert {"sources/shell.c", "sources/linalg.c", "sources/model.h", "sources/buildDescription.xml"} <= names
            z.extract(f"binaries/linux64/{ident}.so", tmp_path)
        deps = subprocess.run(
            ["ldd", str(tmp_path / f"binaries/linux64/{ident}.so")], capture_output=True, text=True, check=True
        ).stdout
        assert "python" not in deps.lower() and "libc.so" in deps, deps
    assert carried_data(native_dir / "AmbRotor.fmu", "rotor")["M"][0] == pytest.approx(79.6)


def test_native_fmus_fail_like_their_twins(tmp_path, native_dir, run_file):
    """A bad actuator parameter and an unknown controller design: the native run fails at
    initialization with the twin's reason, one line, exit 3."""
    for body, reason in (
        ("[parameters.actuator]\nlinear = false\ni_bias = 20.0\n", "i_bias must lie in (0, i_max = 10.0), got 20"),
        ('[parameters.controller]\ndesign = "nope"\n', "unknown controller design"),
    ):
        f = run_file("stop_time = 0.001\nstep = 1e-5\n" + body)
        for extra in ((), ("--native",)):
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
