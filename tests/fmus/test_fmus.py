"""Built FMUs: valid, with units, and equal to their components when stepped through FMI."""

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from amb_cosim import models
from amb_cosim.components.actuator import Actuator, ActuatorParams

from conftest import simulate
from systems import inside

HZ = 2 * np.pi
IDENTS = ["AmbRotor", "AmbActuator", "AmbController", "AmbCompensator"]


@pytest.mark.parametrize("ident", IDENTS)
def test_fmu_validates_with_no_problems(fmu_dir, ident):
    assert validate_fmu(str(fmu_dir / f"{ident}.fmu")) == []


@pytest.mark.parametrize("ident", IDENTS)
def test_every_port_has_an_si_unit(fmu_dir, ident):
    with zipfile.ZipFile(fmu_dir / f"{ident}.fmu") as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    units = {u.get("name") for u in root.iter("Unit")}
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if real is None or sv.get("causality") not in ("input", "output"):
            continue
        if sv.get("name").startswith(("sat_", "contact_", "stator_contact_")) or sv.get("name") in (
            "enable",
            "freeze",
            "reset",
            "updates",
        ):
            assert real.get("unit") is None  # flags and counts: dimensionless
        else:
            assert real.get("unit") in units, sv.get("name")
    # the code bundle is self-contained and uniquely named
    with zipfile.ZipFile(fmu_dir / f"{ident}.fmu") as z:
        names = z.namelist()
    assert any(n.startswith("resources/ambc_") and n.endswith("components/rotor.py") for n in names)
    assert any(n.endswith("machine/rotor.toml") for n in names) and any(
        n.endswith("machine/machine.toml") for n in names
    )


@pytest.mark.parametrize("ident", IDENTS)
def test_fmus_declare_the_hammer_as_default_experiment_display_units_and_discrete_flags(fmu_dir, ident):
    """fmpy reads each FMU's DefaultExperiment as the times of the run file machine.toml names
    (read here from that file), every displacement shows in um and every speed in rpm, and the
    0/1 flags are discrete outputs."""
    import tomllib

    from fmpy import read_model_description

    lantto = models.machine(models.SHIPPED)
    run = tomllib.loads((lantto.folder / lantto.settings["fmus"]["default_experiment"]).read_text())
    md = read_model_description(str(fmu_dir / f"{ident}.fmu"))
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (
        run["start_time"],
        run["stop_time"],
        run["step"],
    )
    shown = {u.name: {d.name: d.factor for d in u.displayUnits} for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.unit == "m":
            assert v.displayUnit == "um" and shown["m"]["um"] == 1e6, v.name
        if v.unit == "rad/s":
            assert v.displayUnit == "rpm" and abs(shown["rad/s"]["rpm"] * 2 * np.pi / 60 - 1) < 1e-15, v.name
        if v.name.startswith(("sat_", "contact_", "stator_contact_")):
            assert v.causality == "output" and v.variability == "discrete", v.name
    assert any(v.name.startswith(("sat_", "contact_")) for v in md.modelVariables) == (
        ident in ("AmbRotor", "AmbActuator")
    )


def test_fmi3_and_native_builds_declare_what_they_can(tmp_path, fmu_cache):
    """The FMI 3.0 builds handle a variable communication step (as their FMI 2.0 twins say), the
    native builds need no execution tool, and both carry the default experiment."""
    from fmpy import read_model_description

    from amb_cosim.fmus.packaging.builder import build

    lantto = models.machine(models.SHIPPED)
    fmi3 = build(lantto, tmp_path / "fmi3", only=["AmbActuator"], fmi=3)["AmbActuator"]
    native = build(lantto, tmp_path / "native", only=["AmbActuator"], native=True)["AmbActuator"]
    for fmu in (fmi3, native):
        assert validate_fmu(str(fmu)) == []
        assert read_model_description(str(fmu)).defaultExperiment.stopTime is not None
    assert read_model_description(str(fmi3)).coSimulation.canHandleVariableCommunicationStepSize
    assert not read_model_description(str(native)).coSimulation.needsExecutionTool


def test_a_default_experiment_that_is_not_there_is_refused(tmp_path):
    (tmp_path / "machine.toml").write_text('name = "m"\n[fmus]\ndefault_experiment = "gone.toml"\n')
    with pytest.raises(models.MachineError, match=r"default_experiment = 'gone.toml': no such file"):
        models.machine(tmp_path)
    (tmp_path / "gone.toml").write_text("stop_time = 1.0\n")
    with pytest.raises(models.MachineError, match="needs numbers stop_time and step"):
        models.machine(tmp_path).default_experiment()


def _rotor_alone(tmp_path, fmu_dir, omega):
    ssd = tmp_path / "rotor.ssd"
    ssd.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="free">
  <ssd:System name="free"><ssd:Elements>
    <ssd:Component name="rotor" source="{inside(fmu_dir / "AmbRotor.fmu", tmp_path, "ours").as_posix()}"/>
  </ssd:Elements></ssd:System></ssd:SystemStructureDescription>""")
    run = tmp_path / "free.toml"
    run.write_text(f"""system = "rotor.ssd"
stop_time = 0.5
step = 1e-5
[parameters.rotor]
g = 0.0
Omega = {omega}
[[events]]
kind = "impulse"
target = "rotor.Fd_1x"
time = 0.0
amplitude = 1000.0
duration = 2e-5
[log]
variables = {{ rotor = ["y_1x", "y_1y"] }}
""")
    return simulate(run, fmu_dir)[1]


def _peaks(t, y, n):
    """Frequencies [Hz] of the n largest spectral peaks after removing the rigid-body drift."""
    m = t > 1e-4
    t, y = t[m], y[m]
    y = y - np.polyval(np.polyfit(t, y, 1), t)
    w = np.hanning(t.size)
    nfft = 1 << 20
    Y = np.abs(np.fft.rfft(y * w, nfft))
    f = np.fft.rfftfreq(nfft, t[1] - t[0])
    band = (f > 300) & (f < 2000)
    idx = np.where(band)[0]
    loc = idx[1:-1][(Y[idx[1:-1]] > Y[idx[:-2]]) & (Y[idx[1:-1]] > Y[idx[2:]])]
    top = loc[np.argsort(Y[loc])[::-1][:n]]
    return np.sort(f[top])


def test_rotor_fmu_free_vibration_spectrum(tmp_path, fmu_dir):
    rec = _rotor_alone(tmp_path, fmu_dir, 0.0)
    f = _peaks(rec.t, rec["rotor"]["y_1x"], 2)
    assert f[0] == pytest.approx(652.0, abs=2.0)
    assert f[1] == pytest.approx(1190.0, abs=3.0)


def test_rotor_fmu_splits_bending_mode_at_540_hz(tmp_path, fmu_dir):
    rec = _rotor_alone(tmp_path, fmu_dir, 540 * HZ)
    f = _peaks(rec.t, rec["rotor"]["y_1x"], 3)
    near = f[(f > 560) & (f < 740)]
    assert near.size == 2, f
    assert near[0] == pytest.approx(626.8, abs=3.0) and near[1] == pytest.approx(678.6, abs=3.0)


def test_actuator_fmu_equals_its_component(tmp_path, fmu_dir):
    """Same inputs through FMI and directly: bit-for-bit the same currents and forces."""
    ssd = tmp_path / "act.ssd"
    ssd.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  version="1.0" name="act"><ssd:System name="act"><ssd:Elements>
  <ssd:Component name="actuator" source="{inside(fmu_dir / "AmbActuator.fmu", tmp_path, "ours").as_posix()}"/></ssd:Elements></ssd:System>
</ssd:SystemStructureDescription>""")
    run = tmp_path / "act.toml"
    run.write_text("""system = "act.ssd"
stop_time = 0.02
step = 1e-4
[[events]]
kind = "sine"
target = "actuator.i_ref_1x"
time = 0.0
amplitude = 4.0
frequency = 150.0
[[events]]
kind = "ramp"
target = "actuator.p_1x"
time = 0.0
value = 1e-4
duration = 0.02
""")
    rec = simulate(run, fmu_dir)[1]
    a = Actuator(ActuatorParams.from_dict(models.load("lantto", "actuator")))
    a.set_steady(np.zeros(4))
    F, iu, V = [], [], []
    for _k, t in enumerate(rec.t):
        i_ref = np.array([4.0 * np.sin(HZ * 150.0 * t), 0, 0, 0])
        pos = np.array([1e-4 * t / 0.02, 0, 0, 0])
        F.append(a.force(pos)[0])
        iu.append(a.i_coil[0])
        V.append(a.V_coil[0])
        a.step(1e-4, i_ref, pos, np.zeros(4))
    np.testing.assert_allclose(rec["actuator"]["i_up_1x"], iu, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(rec["actuator"]["F_1x"], F, rtol=1e-12, atol=1e-9)
    assert np.max(rec["actuator"]["sat_1x"]) == 1.0  # the 4 A, 150 Hz reference saturates V


@pytest.mark.slow
def test_an_fmu_built_after_others_were_loaded_has_its_binaries(tmp_path):
    """`amb-cosim analyze` with only the rotor and actuator FMUs in the cache loads those, then
    builds the controller FMU in the same process: the FMU has its native binaries and the command
    succeeds (an FMU's bundled copy of pythonfmu once shadowed the installed builder there)."""
    import os
    import subprocess
    import sys

    from conftest import cli

    env = {"AMB_COSIM_FMU_DIR": str(tmp_path / "cache")}
    subprocess.run(
        [
            sys.executable,
            "-c",
            "from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure\n"
            "from amb_cosim.models import SHIPPED, machine\n"
            "ensure(machine(SHIPPED), ['AmbRotor', 'AmbActuator'])",
        ],
        check=True,
        env={**os.environ, **env},
        cwd=tmp_path,
    )
    r = cli("analyze", str(models.SHIPPED / "hammer.toml"), "-o", str(tmp_path / "an"), env=env)
    assert r.returncode == 0, r.stderr
    built = list((tmp_path / "cache").rglob("AmbController.fmu"))
    assert len(built) == 1
    with zipfile.ZipFile(built[0]) as z:
        assert any(n.startswith("binaries/linux64/") for n in z.namelist())
