"""Our FMUs and exported .ssp in two third-party masters: libcosim (libcosimpy) and ecos (ecospy).

The hammer system with the linear actuator runs in each of them and in our orchestrator at the
same step. Both masters use the Jacobi scheme (all FMUs step, then outputs are copied to
inputs); our orchestrator does the same with ``coupling = "jacobi"``, so like is compared with
like. Our default Gauss-Seidel ordering evaluates the feedthrough chain y -> i_ref -> F within
the communication point and differs from Jacobi by the two-step delay it removes.
"""

import zipfile

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.load.ssp import NS

from conftest import PULSE, cli, hammer_toml, simulate
from other_masters import run_ecos, run_libcosim

pytestmark = pytest.mark.slow

CH = ("1x", "2x", "1y", "2y")
LOG = {"rotor": ["y_*"]}


@pytest.fixture(scope="module")
def exported(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("ssp")
    for c in ("jacobi", "gauss-seidel"):
        (d / f"{c}.toml").write_text(hammer_toml(stop=0.03, linear=True, coupling=c, log=LOG))
    r = cli("export-ssp", str(d / "jacobi.toml"), "-o", str(d / "hammer.ssp"))
    assert r.returncode == 0, r.stderr
    assert "not in SSP" in r.stdout and "impulse on rotor.Fd_1x" in r.stdout  # the event is reported
    ours = {c: simulate(d / f"{c}.toml", fmu_dir)[1] for c in ("jacobi", "gauss-seidel")}
    return d / "hammer.ssp", ours


def test_ssp_archive_layout(exported):
    ssp, _ = exported
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        assert {
            "SystemStructure.ssd",
            "resources/AmbRotor.fmu",
            "resources/AmbActuator.fmu",
            "resources/AmbController.fmu",
            "resources/actuator.ssv",
        } <= names
        import xml.etree.ElementTree as ET

        root = ET.fromstring(z.read("SystemStructure.ssd"))
        assert len(root.findall(".//ssd:Connection", NS)) == 20
        act = ET.fromstring(z.read("resources/actuator.ssv"))
        vals = {p.get("name"): p[0].get("value") for p in act.iterfind(".//ssv:Parameter", NS)}
    assert vals["linear"] == "true"
    assert float(vals["i_ref0_1y"]) > 0.5  # the levitated start travels with the archive


def _compare(out, ours, n):
    peak = max(np.max(np.abs(ours[f"y_{c}"])) for c in CH)
    assert peak > 50e-6
    return max(np.max(np.abs(out[("rotor", f"y_{c}")] - ours[f"y_{c}"][1 : n + 1])) for c in CH) / peak


@pytest.mark.parametrize("master", ["libcosim", "ecos"])
def test_hammer_in_third_party_master_matches_ours(exported, master):
    ssp, ours = exported
    n = 3000
    run = run_libcosim if master == "libcosim" else run_ecos
    out = run(ssp, 1e-5, n, [("rotor", f"y_{c}") for c in CH], PULSE)
    assert _compare(out, ours["jacobi"]["rotor"], n) < 1e-9
    # our default ordering is a different (delay-free) scheme: close, but not the same numbers
    gs = _compare(out, ours["gauss-seidel"]["rotor"], n)
    assert 1e-6 < gs < 0.05


def test_exported_ssp_runs_in_our_orchestrator_from_its_own_parameter_sets(exported, tmp_path, fmu_dir):
    """The archive carries the whole start: run at 'rest' from its SSV files, it equals the levitated run."""
    ssp, ours = exported
    (tmp_path / "from_ssp.toml").write_text(
        hammer_toml(ssp, stop=0.03, linear=None, coupling="jacobi", start="rest", log=LOG)
    )
    res, rec = simulate(tmp_path / "from_ssp.toml", fmu_dir)
    assert res.status == "ok"
    for c in CH:
        np.testing.assert_array_equal(rec["rotor"][f"y_{c}"], ours["jacobi"]["rotor"][f"y_{c}"])
