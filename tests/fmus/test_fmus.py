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
