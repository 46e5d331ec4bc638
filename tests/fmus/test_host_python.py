"""Our pythonfmu FMUs in a host whose Python has only fmpy and numpy (a fresh venv, installed from
the package registry): the ones that need scipy fail to instantiate and say which package is
missing and how to install it (on standard error, and in the FMI log with logging on); the
actuator, which needs numpy only, instantiates and steps. Every FMU says what its host needs in
its modelDescription and its documentation page."""

import os
import subprocess
import sys
import zipfile
from importlib.metadata import version

import pytest
from fmpy import read_model_description

from amb_cosim import models
from amb_cosim.fmus.packaging.builder import build
from amb_cosim.fmus.packaging.bundle import HOST_TEXT

#: (on one worker: its tests share the venv without scipy)
pytestmark = pytest.mark.xdist_group("bare-python")

#: instantiate (logging on or off) and, if that works, initialize and step once, with fmpy's defaults
LOAD = r"""
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

path, logging = sys.argv[1], sys.argv[2] == "on"
md = read_model_description(path)
cls = FMU2Slave if md.fmiVersion.startswith("2") else FMU3Slave
fmu = cls(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
try:
    fmu.instantiate(loggingOn=logging)
except Exception as e:
    print("FAILED", e)
    sys.exit(0)
if md.fmiVersion.startswith("2"):
    fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, 1e-5)
print("STEPPED")
"""


#: the environment of the bare Python: nothing of this one's path
BARE = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory):
    """A venv with fmpy and numpy only (the versions installed here)."""
    venv = tmp_path_factory.mktemp("bare") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    pins = [f"fmpy=={version('fmpy')}", f"numpy=={version('numpy')}"]
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", *pins], check=True, timeout=900, env=BARE)
    r = subprocess.run([str(py), "-c", "import scipy"], capture_output=True, text=True, env=BARE)
    assert r.returncode != 0  # scipy is really not there
    return py


@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
def test_a_host_without_scipy_is_told_what_to_install(tmp_path, fmu_cache, bare_python, fmi):
    built = build(models.machine(models.SHIPPED), tmp_path, only=["AmbRotor", "AmbActuator"], fmi=fmi)
    load = tmp_path / "load.py"
    load.write_text(LOAD)
    for logging in ("off", "on"):
        r = subprocess.run(
            [str(bare_python), str(load), str(built["AmbRotor"]), logging],
            capture_output=True,
            text=True,
            timeout=300,
            env=BARE,
        )
        assert "FAILED" in r.stdout, r.stdout + r.stderr
        assert "It lacks scipy: pip install scipy" in r.stderr, r.stderr
        if fmi == 2 and logging == "on":  # the FMI log line (fmpy prints what the FMU logs)
            assert "It lacks scipy: pip install scipy" in r.stdout, r.stdout
    r = subprocess.run(
        [str(bare_python), str(load), str(built["AmbActuator"]), "off"],
        capture_output=True,
        text=True,
        timeout=300,
        env=BARE,
    )
    assert "STEPPED" in r.stdout, r.stdout + r.stderr
    for fmu in built.values():
        assert HOST_TEXT[:-1] in read_model_description(str(fmu)).description.replace("This FMU", "this FMU")
        page = "documentation/_main.html" if fmi == 2 else "documentation/index.html"
        with zipfile.ZipFile(fmu) as z:
            assert "pip install numpy scipy" in z.read(page).decode()
