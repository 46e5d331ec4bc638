"""FMI conformance as other masters see it: every Modelica Reference FMU of the fmpy 0.3.21 wheel
(FMI 2.0 and 3.0; Resource rebuilt complete from its sources) alone in our engine, run as a user
runs it (``amb-cosim run``, the MCAP read back), equals ``fmpy.simulate_fmu`` at the same step:
the time grid and every numeric output. The same system exported with ``amb-cosim export-ssp``
runs in ecos (FMI 2.0 and 3.0) and libcosim (FMI 2.0; it refuses 3.0) to the same values.

Each FMU runs its DefaultExperiment (stop time, step; 1/100 of the stop time where it gives no
step), and each case also checks what the FMU shows, so that a constant trace cannot pass.
"""

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from amb_cosim.orchestrator.engine.readback.readback import read_events, read_signals

from conftest import cli
from other_masters import run_ecos, run_libcosim
from reference_fmus import (
    RESOURCE_TEXT,
    complete_resource,
    discarding_stair,
    reference_fmus,
    terminating_stair,
)
from systems import small_system

NAMES = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"]
CASES = [f"{n}_{v}" for n in NAMES for v in ("2.0", "3.0")]
NUMERIC = (
    "Real",
    "Float64",
    "Float32",
    "Integer",
    "Int8",
    "UInt8",
    "Int16",
    "UInt16",
    "Int32",
    "UInt32",
    "Int64",
    "UInt64",
    "Boolean",
    "Enumeration",
)


def shows(case: str, x: dict) -> None:
    """What each FMU is for: its outputs move as the FMU's documentation says."""
    name = case.split("_")[0]
    if name == "BouncingBall":
        assert x["h"].min() >= -1e-9 and (np.diff(np.sign(x["v"])) > 0).sum() >= 2  # it bounces
    elif name == "Dahlquist":
        assert 0 < x["x"][-1] < 1e-3 * x["x"][0]  # x' = -k x decays
    elif name == "Feedthrough":
        assert np.all(x["Float64_continuous_output"] == 0)  # inputs at their start values
    elif name == "Resource":
        assert np.all(x["y"] == ord(RESOURCE_TEXT[0]))  # read from resources/y.txt
    elif name == "Stair":
        assert x["counter"][0] == 1 and np.all(np.diff(x["counter"]) >= 0) and x["counter"][-1] >= 10
    elif name == "VanDerPol":
        assert np.ptp(x["x0"]) > 3.0  # a limit cycle


@pytest.fixture(scope="module")
def fmus():
    refs = dict(reference_fmus())
    for v in ("2.0", "3.0"):
        refs[f"Resource_{v}"] = complete_resource(v)
    return refs


def experiment(fmu) -> tuple[float, float, list[str], dict]:
    """(stop time, step, numeric outputs, {output: kind for other masters}) of an FMU."""
    md = read_model_description(str(fmu))
    stop = float(md.defaultExperiment.stopTime)
    step = float(md.defaultExperiment.stepSize) if md.defaultExperiment.stepSize else stop / 100
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type in NUMERIC]
    kinds = {
        v.name: "boolean"
        if v.type == "Boolean"
        else "real"
        if v.type.startswith(("Real", "Float"))
        else v.type.lower()
        if v.type == "Enumeration"
        else "integer"
        for v in outs
    }
    return stop, step, [v.name for v in outs], kinds


@pytest.fixture(scope="module")
def ours(fmus, tmp_path_factory):
    """{case: (MCAP signals of the FMU, stdout of the run, the run file)}, run once per module."""
    runs = {}

    def run(case):
        if case not in runs:
            d = tmp_path_factory.mktemp(case.replace(".", "_"))
            stop, step, _, _ = experiment(fmus[case])
            small_system(d, "s", {"m": fmus[case]})
            (d / "s.toml").write_text(f'system = "s.ssd"\nstop_time = {stop!r}\nstep = {step!r}\n')
            r = cli("run", str(d / "s.toml"), "-o", str(d / "s.mcap"), "-q")
            assert r.returncode == 0, r.stderr
            runs[case] = read_signals(d / "s.mcap")["/m"], r.stdout, d / "s.toml"
        return runs[case]

    return run


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_alone_in_our_engine_equals_fmpy(case, fmus, ours):
    stop, step, outputs, _ = experiment(fmus[case])
    got, stdout, _ = ours(case)
    ref = simulate_fmu(str(fmus[case]), stop_time=stop, step_size=step, output_interval=step, output=outputs)
    assert len(got["t"]) == len(ref["time"])
    np.testing.assert_allclose(got["t"], ref["time"], rtol=0, atol=1e-9 * step)
    for v in outputs:
        np.testing.assert_array_equal(np.asarray(got[v], dtype=float), np.asarray(ref[v], dtype=float), err_msg=v)
    shows(case, {v: np.asarray(got[v], dtype=float) for v in outputs})
    ended = "terminated" if case == "Stair_2.0" else "ok"  # Stair 2.0 asks to stop at 9 s
    assert f"status           {ended}" in stdout


def masters(case: str) -> list[str]:
    return ["ecos", "libcosim"] if case.endswith("2.0") else ["ecos"]


@pytest.mark.slow
@pytest.mark.parametrize("case,master", [(c, m) for c in CASES for m in masters(c)])
def test_exported_ssp_in_other_masters_equals_our_run(case, master, fmus, ours, tmp_path):
    """Over the points our run reached (Stair 2.0: to 9 s; see the next test for what the other
    masters do with its end). Neither master has Enumeration variables (ecos: "unsupported
    type, skipping"; libcosim lists none): Feedthrough's Enumeration_output is left out."""
    _, step, outputs, kinds = experiment(fmus[case])
    outputs = [v for v in outputs if kinds[v] != "enumeration"]
    got, _, run = ours(case)
    ssp = tmp_path / "s.ssp"
    r = cli("export-ssp", str(run), "-o", str(ssp))
    assert r.returncode == 0, r.stderr
    n = len(got["t"]) - 1
    if case == "Stair_2.0" and master == "libcosim":
        n -= 1  # libcosim keeps the outputs before the Discarded last step
    other = (run_ecos if master == "ecos" else run_libcosim)(
        ssp, step, n, [("m", v) for v in outputs], kinds={("m", v): kinds[v] for v in outputs}
    )
    for v in outputs:
        np.testing.assert_array_equal(other[("m", v)], np.asarray(got[v][1 : n + 1], dtype=float), err_msg=v)


@pytest.mark.slow
def test_stair_2_termination_as_other_masters_handle_it(fmus, ours, tmp_path):
    """Stair 2.0's doStep from 8.8 s returns Discard with the Terminated status. Our engine and
    fmpy end there with the step's result (counter 10 at 9 s, status terminated, the event on
    /events); ecos takes the step's outputs and steps on as if nothing were asked (11 at 10 s);
    libcosim keeps the outputs of the last successful step (9) from then on."""
    got, stdout, run = ours("Stair_2.0")
    assert got["t"][-1] == pytest.approx(9.0) and got["counter"][-1] == 10
    assert "terminated by m at t = 9 s" in stdout
    assert any(e["message"] == "terminated by m at t = 9 s" for e in read_events(run.with_suffix(".mcap")))
    ssp = tmp_path / "s.ssp"
    assert cli("export-ssp", str(run), "-o", str(ssp)).returncode == 0
    rec, kind = [("m", "counter")], {("m", "counter"): "integer"}
    assert run_ecos(ssp, 0.2, 50, rec, kinds=kind)[("m", "counter")][[44, 49]].tolist() == [10, 11]
    assert run_libcosim(ssp, 0.2, 50, rec, kinds=kind)[("m", "counter")][[43, 44, 49]].tolist() == [9, 9, 9]


@pytest.mark.slow
def test_libcosim_refuses_fmi_3(fmus, ours, tmp_path):
    """libcosim (libcosimpy 0.0.6) loads FMI 1.0 and 2.0 only: the FMI 3.0 cases run in ecos alone."""
    from libcosimpy.CosimExecution import CosimExecution

    _, _, run = ours("Dahlquist_3.0")
    ssp = tmp_path / "d.ssp"
    assert cli("export-ssp", str(run), "-o", str(ssp)).returncode == 0
    with pytest.raises(Exception, match="Unable to create execution"):
        CosimExecution.from_ssp_file(str(ssp), step_size=100_000_000)


@pytest.mark.slow
def test_fmi3_terminate_simulation_ends_the_run_as_fmpy_ends_it(tmp_path):
    """FMI 3.0's terminateSimulation from fmi3DoStep (Stair 3.0 built to pass its model's flag on,
    as Stair 2.0 does with Discard and Terminated): status terminated at the FMU's
    lastSuccessfulTime, exit 0, the same time grid and counter as fmpy.simulate_fmu."""
    fmu = terminating_stair()
    small_system(tmp_path, "s", {"stair": fmu})
    (tmp_path / "s.toml").write_text('system = "s.ssd"\nstop_time = 10.0\nstep = 0.2\n')
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "s.mcap"))
    assert r.returncode == 0, r.stderr
    assert "status           terminated  (terminated by stair at t = 9 s (it asked to terminate))" in r.stdout
    got = read_signals(tmp_path / "s.mcap")["/stair"]
    ref = simulate_fmu(str(fmu), stop_time=10.0, step_size=0.2, output_interval=0.2, output=["counter"])
    np.testing.assert_array_equal(got["t"], ref["time"])
    np.testing.assert_array_equal(got["counter"], ref["counter"])
    assert got["t"][-1] == pytest.approx(9.0) and got["counter"][-1] == 10


@pytest.mark.slow
def test_a_discard_without_termination_is_a_failure_naming_fmu_time_and_message(tmp_path):
    """Discard without the Terminated status: the step could not be completed and the FMU did not
    ask to end, so the run fails (exit 3) naming the FMU and the time; with --fmu-log the FMU's
    own OK-status explanation ends the line too and is on /events."""
    small_system(tmp_path, "s", {"stair": discarding_stair()})
    (tmp_path / "s.toml").write_text('system = "s.ssd"\nstop_time = 10.0\nstep = 0.2\n')
    line = "component 'stair': fmi2DoStep failed at t = 8.8 s (Discard: the step could not be completed)"
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "a.mcap"), "-q")
    assert r.returncode == 3 and line in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert "cannot step on" not in r.stderr  # an OK-status line: kept with --fmu-log only
    assert read_signals(tmp_path / "a.mcap")["/stair"]["t"][-1] == pytest.approx(8.8)
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "b.mcap"), "-q", "--fmu-log")
    assert r.returncode == 3
    assert f"{line}: cannot step on from 8.8 s after the 10th count" in r.stderr
    logged = [e for e in read_events(tmp_path / "b.mcap") if e["name"] == "stair"]
    assert [(e["message"], e["category"], e["status"]) for e in logged] == [
        ("cannot step on from 8.8 s after the 10th count", "logEvents", "OK")
    ]
