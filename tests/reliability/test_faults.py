"""Faults inside an FMU, driven through real processes: our rotor plus a ``Fault`` FMU that
raises, returns Error, outputs NaN or kills the process. The run ends with the documented exit
code and one clear line, the recording is finished (or, for a killed process, recoverable), the
extracted FMU folders are gone, and the process never dies of a signal."""

from pathlib import Path

import pytest

from amb_cosim.orchestrator.engine.readback.readback import info, read_events, read_signals

from conftest import cli
from fault_fmu import build
from systems import inside

REPEATS = 20


@pytest.fixture(scope="module")
def fault_fmu(tmp_path_factory):
    return build(tmp_path_factory.mktemp("fault"))


def system(tmp_path: Path, fault: Path, fmu_dir: Path, mode: int) -> Path:
    (tmp_path / "f.ssd").write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="f">
  <ssd:System name="f"><ssd:Elements>
    <ssd:Component name="rotor" source="{inside(fmu_dir / "AmbRotor.fmu", tmp_path, "ours").as_posix()}"/>
    <ssd:Component name="fault" source="{inside(fault, tmp_path, "fault").as_posix()}"><ssd:ParameterBindings><ssd:ParameterBinding>
      <ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="mode"><ssv:Integer value="{mode}"/></ssv:Parameter>
        <ssv:Parameter name="t_fault"><ssv:Real value="0.005"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    </ssd:Component>
  </ssd:Elements><ssd:Connections>
    <ssd:Connection startElement="fault" startConnector="y" endElement="rotor" endConnector="Fd_1x"/>
    <ssd:Connection startElement="rotor" startConnector="y_1x" endElement="fault" endConnector="u"/>
  </ssd:Connections></ssd:System></ssd:SystemStructureDescription>""")
    run = tmp_path / "f.toml"
    run.write_text('system = "f.ssd"\nstop_time = 0.01\nstep = 1e-4\n[parameters.rotor]\ng = 0.0\n')
    return run


def run_isolated(tmp_path: Path, run: Path, out: Path):
    tmp = tmp_path / f"tmp_{out.stem}"
    tmp.mkdir()
    r = cli("run", str(run), "-o", str(out), "-q", env={"TMPDIR": str(tmp)})
    return r, tmp


@pytest.mark.slow
@pytest.mark.parametrize(
    "mode,code,needle",
    [
        (1, 3, "fmi2DoStep failed at t = 0.005"),
        (2, 0, "terminated by fault at t = 0.005 s"),  # pythonfmu: Discard with the Terminated status
        (3, 1, "fault output(s) y not finite at t = 0.0051"),
    ],
)
def test_fault_ends_the_run_cleanly(tmp_path, fault_fmu, fmu_dir, mode, code, needle):
    run = system(tmp_path, fault_fmu, fmu_dir, mode)
    for i in range(REPEATS if mode == 1 else 3):  # the raising FMU crashed 1 run in 3 at exit
        out = tmp_path / f"m{mode}_{i}.mcap"
        r, tmp = run_isolated(tmp_path, run, out)
        assert r.returncode == code, (i, r.returncode, r.stderr)
        assert needle in r.stdout + r.stderr and "Traceback" not in r.stderr, r.stderr
        d = info(out)  # finished: summary present
        assert d["status"] == {0: "terminated", 1: "diverged", 3: "error"}[code]
        rot = read_signals(out)["/rotor"]
        assert rot["t"][-1] >= 0.005 - 1e-9  # everything up to the fault is kept
        assert any(needle.split(" at ")[0] in e["message"] for e in read_events(out))
        assert list(tmp.iterdir()) == [], list(tmp.iterdir())


@pytest.mark.slow
def test_an_fmu_that_kills_the_process_leaves_a_recoverable_file(tmp_path, fault_fmu, fmu_dir):
    run = system(tmp_path, fault_fmu, fmu_dir, 4)
    out = tmp_path / "killed.mcap"
    r, _ = run_isolated(tmp_path, run, out)
    assert r.returncode == 7
    fixed = tmp_path / "fixed.mcap"
    rr = cli("recover", str(out), "-o", str(fixed))
    assert rr.returncode == 0 and "Traceback" not in rr.stderr, rr.stderr
    # the header, the run's metadata and attachments, the channels and the first point were in
    # the file before the first step; the 50 points up to the fault (well under a second) were not
    d = info(fixed)
    assert d["metadata"]["run"]["system"].endswith("f.ssd"), d["metadata"]
    assert {"f.ssd", "f.toml"} <= set(d["attachments"]), d["attachments"]
    rotor = read_signals(fixed)["/rotor"]
    assert rotor["t"][0] == 0.0 and rotor["t"].size >= 1
