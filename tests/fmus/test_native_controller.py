"""Native (C) controller FMUs from export_controller: the twin of the pythonfmu FMU of the same
design in every shipped benchmark system (within 1e-9 of the peak), valid, free of Python,
steppable by a plain C host, rebuildable from its sources/ with fmpy's CMake build."""

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from amb_cosim import models
from amb_cosim.fmus.packaging.export_controller import carried_design, export_design_file
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LINK_LIBM, cli

HOST = Path(__file__).resolve().parents[1] / "c_host" / "host.c"
# machine folder, run file
SYSTEMS = [("wie_bernstein", "impulse.toml"), ("msd", "impulse.toml"), ("ackermann", "move.toml")]


def native_of(machine: str, tmp_path, fmi: int = 2):
    m = models.machine(models.DATA / machine)
    return export_design_file(
        m.files["design"], tmp_path / f"{machine.title().replace('_', '')}Native{fmi}.fmu", native=True, fmi=fmi
    )


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("machine,run", SYSTEMS, ids=[s[0] for s in SYSTEMS])
def test_native_equals_its_pythonfmu_twin(tmp_path, fmu_cache, machine, run, fmi):
    """The machine's run with its pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) controller FMU and
    with the native one of the same version swapped in: every logged signal within 1e-9 of its
    peak (SISO 15 states; MIMO 2 x 2; a static gain sampled every 16 macro steps)."""
    fmu = native_of(machine, tmp_path, fmi)
    a, b = tmp_path / "py.mcap", tmp_path / "native.mcap"
    version = ("--fmi", str(fmi))
    r = cli("run", str(models.DATA / machine / run), "-o", str(a), "-q", *version)
    assert r.returncode == 0, r.stderr
    r = cli("run", str(models.DATA / machine / run), "-o", str(b), "-q", *version, "--swap", f"controller={fmu}")
    assert r.returncode == 0, r.stderr
    sa, sb = read_signals(a), read_signals(b)
    assert sa.keys() == sb.keys()
    for topic in sa:
        assert sa[topic].keys() == sb[topic].keys()
        for k, v in sa[topic].items():
            peak = np.max(np.abs(v))
            assert np.max(np.abs(v - sb[topic][k])) <= 1e-9 * max(peak, 1e-300), (topic, k)
    assert np.max(np.abs(sa["/controller"][next(k for k in sa["/controller"] if k != "t")])) > 0


@pytest.mark.parametrize("fmi", [2, 3])
def test_native_fmu_is_valid_with_the_ports_of_its_twin_and_no_python(tmp_path, fmu_cache, fmi):
    """fmpy validates it; variables (name, causality, kind, unit, value reference, start) and
    feedthrough equal the pythonfmu (pythonfmu3) twin's; its binary needs no libpython."""
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu

    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure
    from amb_cosim.orchestrator.engine.load.fmu import FmuInstance

    fmu = native_of("msd", tmp_path, fmi)
    assert validate_fmu(str(fmu)) == []
    twin = ensure(models.machine(models.DATA / "msd"), ["AmbDesignController"], fmi=fmi)["AmbDesignController"]
    ma, mb = read_model_description(str(twin)), read_model_description(str(fmu))
    assert ma.fmiVersion == mb.fmiVersion == f"{fmi}.0"
    assert [(v.name, v.causality, v.type, v.unit, v.valueReference, v.start) for v in ma.modelVariables] == [
        (v.name, v.causality, v.type, v.unit, v.valueReference, v.start) for v in mb.modelVariables
    ]
    a, b = FmuInstance("a", twin), FmuInstance("b", fmu)
    try:
        assert {n: (v.causality, v.kind, v.unit) for n, v in a.variables.items()} == {
            n: (v.causality, v.kind, v.unit) for n, v in b.variables.items()
        }
        assert a.feedthrough == b.feedthrough
    finally:
        a.close()
        b.close()
    lib = f"binaries/{'linux64' if fmi == 2 else 'x86_64-linux'}/MsdNative{fmi}.so"
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        assert {"sources/lti_controller.c", "sources/model.h", "sources/buildDescription.xml"} <= set(names)
        z.extract(lib, tmp_path)
    deps = subprocess.run(["ldd", str(tmp_path / lib)], capture_output=True, text=True, check=True).stdout
    assert "python" not in deps.lower() and "libc.so" in deps
    assert carried_design(fmu)["continuous"]  # the loop analysis can read it


def host_output(tmp_path, lib, guid, h, steps, u):
    """The plain C host's output (value reference 1) with the input (value reference 0) held at ``u``."""
    exe = tmp_path / "host"
    if not exe.is_file():
        subprocess.run(["cc", "-std=c99", "-O2", str(HOST), "-o", str(exe), "-ldl"], check=True)
    r = subprocess.run(
        [str(exe), "2", str(lib), guid, repr(h), str(steps), f"0={u!r}", "1"],
        capture_output=True,
        text=True,
        check=False,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert r.returncode == 0, r.stderr
    return np.array([float(x) for x in r.stdout.split()])


def test_a_plain_c_host_steps_it_and_a_rebuild_from_sources_agrees(tmp_path):
    """A C program (compiled here with cc, no Python) dlopens the Wie-Bernstein native controller,
    holds y = 0.01 for 50 steps of 1 ms: its outputs are the discrete design's (y = C x + D u,
    x' = A x + B u, from the design the FMU carries) to 1e-12; the FMU unzipped without binaries
    and rebuilt from sources/ with fmpy's build_platform_binary (CMake) gives the same outputs."""
    from fmpy.build import build_platform_binary
    from fmpy.model_description import read_model_description

    fmu = native_of("wie_bernstein", tmp_path)
    guid = read_model_description(str(fmu)).guid
    d = carried_design(fmu)
    n = d["states"]
    A, B, C, D = (np.reshape(d[k], s) for k, s in (("A", (n, n)), ("B", (n, 1)), ("C", (1, n)), ("D", (1, 1))))
    x, want = np.zeros(n), []
    for _ in range(51):
        want.append((C @ x + D[:, 0] * 0.01)[0])
        x = A @ x + B[:, 0] * 0.01
    unz = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(unz)
    got = host_output(tmp_path, unz / "binaries/linux64/WieBernsteinNative2.so", guid, 1e-3, 50, 0.01)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
    shutil.rmtree(unz / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unz, build_dir=tmp_path / "cmake", cmake_options=LINK_LIBM)
    again = host_output(tmp_path, unz / "binaries/linux64/WieBernsteinNative2.so", guid, 1e-3, 50, 0.01)
    np.testing.assert_allclose(again, got, rtol=1e-13, atol=1e-13 * np.max(np.abs(got)))


def test_steady_start_and_an_integrator_without_one(tmp_path):
    """u0 puts the native state at its equilibrium like the twin's (a lead filter: output at t = 0
    equals its DC gain times u0, held over steps); an integrator driven by a nonzero u0 refuses to
    initialize with the reason logged."""
    import control

    from amb_cosim.fmus.packaging.export_controller import export_controller
    from amb_cosim.orchestrator.engine.load.fmu import FmuInstance

    lead = -control.tf([2e4 * 1e-3, 2e4], [1e-4, 1.0])
    fmu = export_controller(
        lead,
        tmp_path / "Lead.fmu",
        inputs=["y"],
        outputs=["i"],
        Ts=1e-4,
        native=True,
        steady_input=[1e-3],
        input_unit="m",
        output_unit="A",
    )
    f = FmuInstance("lead", fmu)
    try:
        f.setup(0.0, 1.0)
        f.enter_init()
        f.set_value("y", 1e-3)
        f.exit_init()
        out = [f.get_value("i")]
        for k in range(5):
            f.do_step(k * 1e-4, 1e-4)
            out.append(f.get_value("i"))
    finally:
        f.close()
    np.testing.assert_allclose(out, -2e4 * 1e-3, rtol=1e-12)
    integ = export_controller(
        control.tf([1.0], [1.0, 0.0]), tmp_path / "Integ.fmu", Ts=1e-3, native=True, steady_input=[1.0]
    )
    g = FmuInstance("integ", integ)
    try:
        g.setup(0.0, 1.0)
        g.enter_init()
        with pytest.raises(RuntimeError):
            g.exit_init()
    finally:
        g.close()


@pytest.mark.slow
def test_build_and_run_native(tmp_path, fmu_cache):
    """`amb-cosim build --native --machine` builds the machine's native FMUs into the cache's
    native/ folder; `run --native` uses them (recorded in the MCAP's run metadata) and gives the
    pythonfmu run's signals within 1e-9 of the peak; a machine without any (the MBC500's voltage plant and servo
    controller have none) is one line, exit 2."""
    import json

    from amb_cosim.orchestrator.engine.readback.readback import info

    wb = models.DATA / "wie_bernstein"
    r = cli("build", "--native", "--machine", str(wb))
    assert r.returncode == 0 and "native" in r.stdout and "AmbDesignController" in r.stdout, r.stderr
    a, b = tmp_path / "py.mcap", tmp_path / "native.mcap"
    assert cli("run", str(wb / "impulse.toml"), "-o", str(a), "-q").returncode == 0
    r = cli("run", str(wb / "impulse.toml"), "-o", str(b), "-q", "--native")
    assert r.returncode == 0, r.stderr
    fmus = json.loads(info(b)["metadata"]["run"]["fmus"])
    assert "/native/" in fmus["controller"]["path"] and "/native/" not in fmus["plant"]["path"]
    sa, sb = read_signals(a), read_signals(b)
    for topic in sa:
        for k, v in sa[topic].items():
            assert np.max(np.abs(v - sb[topic][k])) <= 1e-9 * max(np.max(np.abs(v)), 1e-300), (topic, k)
    r = cli("build", "--native", "--machine", str(models.DATA / "mbc500"))
    assert r.returncode == 2 and "none of the FMUs with a native build" in r.stderr
