"""Run-up with and without unbalance compensation (Fig 44) and balancing with the AMB (Sec 4.4)."""

import numpy as np
import pytest

from amb_cosim.orchestrator.amb.analysis.unbalance import balance, recorded_machine, sync_table

from conftest import LANTTO, cli

#: (on one worker: its tests share the two run-ups)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("runup")]


@pytest.fixture(scope="module")
def runups(tmp_path_factory, fmu_cache):
    """The shipped run-ups with and without compensation, with the native FMUs (their pythonfmu
    twins give the same compensated run-up within 1e-9: tests/fmus/test_native_machine.py)."""
    d = tmp_path_factory.mktemp("runup")
    out = {}
    for mode in ("comp", "nocomp"):
        m = d / f"{mode}.mcap"
        r = cli("run", str(LANTTO / f"runup_{mode}.toml"), "-o", str(m), "-q", "--native")
        assert r.returncode == 0, r.stderr
        out[mode] = m
    return out


def test_compensation_removes_the_synchronous_control_current(runups, tmp_path):
    c, n = sync_table(runups["comp"]), sync_table(runups["nocomp"])
    band = lambda d: (d["speed_hz"] > 110) & (d["speed_hz"] < 530)
    ic = np.interp(n["speed_hz"][band(n)], c["speed_hz"], c["amplitude"]["i_ref_2x"])
    inc = n["amplitude"]["i_ref_2x"][band(n)]
    assert np.median(inc / ic) > 10  # a factor 10 and more above ~100 Hz
    assert np.quantile(inc / ic, 0.1) > 5
    # and the compensator stays stable over the whole run-up: no growth of the compensated amplitude
    assert np.max(c["amplitude"]["i_ref_2x"][c["speed_hz"] > 110]) < 0.5 * np.max(inc)
    png, csv = tmp_path / "sync.png", tmp_path / "sync.csv"
    r = cli("sync", str(runups["comp"]), str(runups["nocomp"]), "-o", str(png), "--csv", str(csv))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:4] == b"\x89PNG" and csv.read_text().startswith("file,t_s,speed_hz")


IMPOSED = np.array([8e-4, 0.0, 8e-4j])  # runup_comp.toml: 800 g mm in plane 1 at 0 deg, plane 3 at 90 deg


def assert_recovered(U: np.ndarray) -> None:
    """The bar for a noise-free estimate: the loaded planes within 1 % and 1 deg, the empty
    plane below 2 % of the imposed unbalance."""
    for k in (0, 2):
        assert abs(U[k]) == pytest.approx(abs(IMPOSED[k]), rel=0.01), (k, abs(U[k]))
        assert abs(np.degrees(np.angle(U[k] / IMPOSED[k]))) < 1.0, (k, np.degrees(np.angle(U[k])))
    assert abs(U[1]) < 0.02 * abs(IMPOSED[0]), abs(U[1])


def test_noise_free_balancing_is_unbiased(runups):
    """The compensated run-up, no sensor noise: the imposed unbalance recovered to that bar
    over the whole band and in each of the bands 200-300, 300-450 and 450-540 Hz. Before (a T of
    3 modes for the 4-mode rotor, the compensator's residual force ignored) it was 864 / 88 / 799
    g mm at -2.4 / 147 / 90.2 deg; with 3 modes it still is biased (the check the fix is the fix)."""
    m = recorded_machine(runups["comp"])
    d = balance(runups["comp"], m)
    assert d["modes"] == 4 and d["force_corrected"]
    assert_recovered(d["U_bp"])
    for band in ((200, 300), (300, 450), (450, 540)):
        U = balance(runups["comp"], m, *band)["U_bp"]
        for k in (0, 2):  # the low band separates plane 2 least: 3 %
            assert (
                abs(U[k]) == pytest.approx(abs(IMPOSED[k]), rel=0.015)
                and abs(np.degrees(np.angle(U[k] / IMPOSED[k]))) < 1.5
            )
        assert abs(U[1]) < 0.04 * abs(IMPOSED[0])
    assert abs(balance(runups["comp"], m, modes=3)["U_bp"][0]) > 1.05 * abs(IMPOSED[0])


def test_balancing_from_constant_speed_runs(tmp_path, fmu_dir):
    """The same unbalance at constant 300, 420 and 540 Hz (2 s each, the compensator converging in
    the first second, which --skip leaves out): recovered to the same bar through the CLI."""
    runs = []
    base = (LANTTO / "unbalance_540.toml").read_text()
    for f in (300, 420, 540):
        run = tmp_path / f"u{f}.toml"
        run.write_text(
            base.replace("3392.9200658769764", repr(2 * np.pi * f)).replace(
                'system = "system_unbalance.ssd"', f'system = "{(LANTTO / "system_unbalance.ssd").as_posix()}"'
            )
        )
        out = tmp_path / f"u{f}.mcap"
        r = cli("run", str(run), "-o", str(out), "-q", "--native")
        assert r.returncode == 0, r.stderr
        runs.append(out)
    d = balance(runs, recorded_machine(runs[0]), skip=1.0)
    assert d["recordings"] == 3 and d["speeds"] == 30
    assert_recovered(d["U_bp"])
    r = cli("balance", *map(str, runs), "--skip", "1.0")
    assert r.returncode == 0 and "30 windows of 3 recording(s)" in r.stdout, r.stderr
    r = cli("balance", str(runs[0]), "--skip", "1.0")  # one speed cannot separate 3 planes
    assert r.returncode == 2 and "do not separate 3 balancing planes" in r.stderr


def test_balancing_recovers_the_imposed_unbalance(runups):
    """800 g mm in planes 1 and 3, 90 deg apart, recovered from one run-up with 5 um sensor noise."""
    d = balance(runups["comp"], recorded_machine(runups["comp"]), noise=5e-6)  # the machine of the recorded system
    assert (d["from_hz"], d["to_hz"], d["modes"]) == (200.0, 540.0, 4)  # its [balance] defaults
    U = d["U_bp"]
    imposed = np.array([8e-4, 0.0, 8e-4j])
    for k in (0, 2):
        assert abs(U[k]) == pytest.approx(abs(imposed[k]), rel=0.10)
        assert abs(np.degrees(np.angle(U[k] / imposed[k]))) < 10.0
    assert abs(U[1]) < 0.15 * abs(imposed[0])
