"""A system runs only the FMUs it brings: an .ssd source outside the .ssd's folder (absolute,
``../``, a symbolic link leading out, or out of an .ssp archive) is refused in one line before
any FMU is loaded, unless the user allows it (``--allow-external-fmus``, ``external_fmus=True``).

The FMU used here, ``Trace``, appends a line to the file named by ``AMB_TEST_TRACE`` when it is
instantiated: a refused FMU must leave no line."""

import os
import zipfile
from pathlib import Path

import pytest

from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.errors import UserError
from amb_cosim.orchestrator.engine.run import load

from conftest import build_python_fmu, cli
from systems import SSD_HEAD

TRACE = '''
import os
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Trace(Fmi2Slave):
    """y = 1; instantiating it appends a line to $AMB_TEST_TRACE."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if "AMB_TEST_TRACE" in os.environ:  # (pythonfmu also instantiates it while building)
            with open(os.environ["AMB_TEST_TRACE"], "a") as f:
                f.write("instantiated\\n")
        self.y = 1.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, dt):
        return True
'''


@pytest.fixture(scope="module")
def trace_fmu(tmp_path_factory) -> Path:
    return build_python_fmu(TRACE, "amb_test_trace", tmp_path_factory.mktemp("elsewhere"), "Trace")


@pytest.fixture
def trace(tmp_path, monkeypatch) -> Path:
    """The trace file, named in this process's environment (and so in the CLI's)."""
    f = tmp_path / "trace.txt"
    monkeypatch.setenv("AMB_TEST_TRACE", str(f))
    return f


def ssd_naming(source: str) -> str:
    """An .ssd whose one component ``t`` has ``source``."""
    return (
        SSD_HEAD.format(name="s")
        + f'<ssd:Component name="t" source="{source}"/></ssd:Elements></ssd:System></ssd:SystemStructureDescription>'
    )


def system_naming(folder: Path, source: str) -> Path:
    """A run file and an .ssd in ``folder`` whose one component has ``source``."""
    folder.mkdir(exist_ok=True)
    (folder / "s.ssd").write_text(ssd_naming(source))
    run = folder / "run.toml"
    run.write_text('system = "s.ssd"\nstop_time = 0.002\nstep = 0.001\n')
    return run


def refused(r, source: str) -> None:
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"source {source!r} lies outside" in r.stderr and "--allow-external-fmus" in r.stderr, r.stderr


@pytest.mark.parametrize("how", ["absolute", "parent", "link"])
def test_a_source_outside_the_system_folder_is_refused_before_loading(tmp_path, trace_fmu, trace, how):
    folder = tmp_path / "received"
    folder.mkdir()
    if how == "absolute":
        source = trace_fmu.as_posix()
    elif how == "parent":
        source = os.path.relpath(trace_fmu, folder)
        assert source.startswith("..")
    else:
        (folder / "Trace.fmu").symlink_to(trace_fmu)
        source = "Trace.fmu"
    run = system_naming(folder, source)
    out = tmp_path / "x.mcap"
    refused(cli("run", str(run), "-o", str(out)), source)
    assert not trace.exists() and not out.exists()  # nothing instantiated, nothing written
    refused(cli("export-ssp", str(run), "-o", str(tmp_path / "x.ssp")), source)
    assert not trace.exists()

    r = cli("run", str(run), "-o", str(out), "--allow-external-fmus")
    assert r.returncode == 0, r.stderr
    assert trace.read_text() == "instantiated\n" and out.is_file()


def test_the_same_fmu_inside_the_folder_runs_without_the_flag(tmp_path, trace_fmu, trace):
    folder = tmp_path / "own"
    folder.mkdir()
    (folder / "fmus").mkdir()
    (folder / "fmus" / "Trace.fmu").write_bytes(trace_fmu.read_bytes())
    r = cli("run", str(system_naming(folder, "fmus/../fmus/Trace.fmu")), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 0, r.stderr
    assert trace.read_text() == "instantiated\n"


def test_an_archive_cannot_name_an_fmu_outside_itself(tmp_path, trace_fmu, trace):
    text = ssd_naming("../elsewhere/Trace.fmu")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "elsewhere" / "Trace.fmu").write_bytes(trace_fmu.read_bytes())
    ssp = tmp_path / "s.ssp"
    with zipfile.ZipFile(ssp, "w") as z:
        z.writestr("SystemStructure.ssd", text)
    run = tmp_path / "run.toml"
    run.write_text('system = "s.ssp"\nstop_time = 0.002\nstep = 0.001\n')
    r = cli("run", str(run), "-o", str(tmp_path / "x.mcap"))
    refused(r, "../elsewhere/Trace.fmu")
    assert "the archive" in r.stderr and not trace.exists()


def test_python_callers_allow_external_fmus_by_name(tmp_path, trace_fmu, trace):
    cfg = read_run(system_naming(tmp_path / "received", trace_fmu.as_posix()))
    with pytest.raises(UserError, match="lies outside"):
        load(cfg, extensions=amb_extensions())
    assert not trace.exists()
    sim = load(cfg, extensions=amb_extensions(), external_fmus=True)
    sim.system.close()
    assert trace.read_text() == "instantiated\n"


def test_a_swapped_in_fmu_is_the_callers_choice(tmp_path, trace_fmu, trace):
    """--swap names an FMU on the command line: the user chose it, wherever it lies."""
    folder = tmp_path / "own"
    folder.mkdir()
    (folder / "Trace.fmu").write_bytes(trace_fmu.read_bytes())
    r = cli("run", str(system_naming(folder, "Trace.fmu")), "-o", str(tmp_path / "x.mcap"), "--swap", f"t={trace_fmu}")
    assert r.returncode == 0, r.stderr
    assert trace.read_text() == "instantiated\n"
