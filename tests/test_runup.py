"""Run-up with and without unbalance compensation (Fig 44) and balancing with the AMB (Sec 4.4)."""
import numpy as np
import pytest

from conftest import LANTTO, cli
from amb_cosim.orchestrator.amb.unbalance import balance, recorded_machine, sync_table

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runups(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("runup")
    out = {}
    for mode in ("comp", "nocomp"):
        m = d / f"{mode}.mcap"
        r = cli("run", str(LANTTO / f"runup_{mode}.toml"), "-o", str(m), "-q")
        assert r.returncode == 0, r.stderr
        out[mode] = m
    return out


def test_compensation_removes_the_synchronous_control_current(runups, tmp_path):
    c, n = sync_table(runups["comp"]), sync_table(runups["nocomp"])
    band = lambda d: (d["speed_hz"] > 110) & (d["speed_hz"] < 530)
    ic = np.interp(n["speed_hz"][band(n)], c["speed_hz"], c["amplitude"]["i_ref_2x"])
    inc = n["amplitude"]["i_ref_2x"][band(n)]
    assert np.median(inc / ic) > 10                                   # a factor 10 and more above ~100 Hz
    assert np.quantile(inc / ic, 0.1) > 5
    # and the compensator stays stable over the whole run-up: no growth of the compensated amplitude
    assert np.max(c["amplitude"]["i_ref_2x"][c["speed_hz"] > 110]) < 0.5 * np.max(inc)
    png, csv = tmp_path / "sync.png", tmp_path / "sync.csv"
    r = cli("sync", str(runups["comp"]), str(runups["nocomp"]), "-o", str(png), "--csv", str(csv))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:4] == b"\x89PNG" and csv.read_text().startswith("file,t_s,speed_hz")


def test_balancing_recovers_the_imposed_unbalance(runups):
    """800 g mm in planes 1 and 3, 90 deg apart, recovered from one run-up with 5 um sensor noise."""
    d = balance(runups["comp"], recorded_machine(runups["comp"]), noise=5e-6)   # the machine of the recorded system
    assert (d["from_hz"], d["to_hz"], d["modes"]) == (200.0, 540.0, 3)          # its [balance] defaults
    U = d["U_bp"]
    imposed = np.array([8e-4, 0.0, 8e-4j])
    for k in (0, 2):
        assert abs(U[k]) == pytest.approx(abs(imposed[k]), rel=0.10)
        assert abs(np.degrees(np.angle(U[k] / imposed[k]))) < 10.0
    assert abs(U[1]) < 0.15 * abs(imposed[0])
