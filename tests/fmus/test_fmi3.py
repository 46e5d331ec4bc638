"""Our FMUs built for FMI 3.0 with pythonfmu3: valid, and the same numbers as the FMI 2.0 build."""

import json
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from amb_cosim.fmus.packaging.bundle import FMUS, available
from amb_cosim.models import DATA, machine
from amb_cosim.orchestrator.engine.readback.readback import info, read_signals

from conftest import PULSE, cli, hammer_toml, simulate
from other_masters import run_ecos

CH = ("1x", "2x", "1y", "2y")


def hammer(linear: bool, swap: dict | None = None, coupling="gauss-seidel", stop=0.03) -> str:
    return hammer_toml(
        stop=stop, linear=linear, coupling=coupling, swap=swap, log={"rotor": ["y_*"], "actuator": ["i_up_*", "V_up_*"]}
    )


#: every FMU of ours, by the shipped machine it is built for
BUILDS = [
    (m, ident)
    for m in ("lantto", "mbc500", "wie_bernstein", "ackermann", "msd")
    for ident in available(machine(DATA / m))
]


def test_every_fmu_of_ours_is_built_for_a_shipped_machine():
    assert {ident for _, ident in BUILDS} == set(FMUS)


@pytest.mark.parametrize("name,ident", BUILDS, ids=[f"{m}-{i}" for m, i in BUILDS])
def test_fmi3_fmus_validate_with_the_ports_of_the_fmi2_build(fmu_cache, name, ident):
    """fmpy validate passes; same names, causalities, units and feedthrough as the FMI 2.0 build."""
    from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure

    m = machine(DATA / name)
    path, path2 = ensure(m, [ident], fmi=3)[ident], ensure(m, [ident], fmi=2)[ident]
    assert validate_fmu(str(path)) == []
    from amb_cosim.orchestrator.engine.load.fmu import FmuInstance

    f2, f3 = FmuInstance("a", path2), FmuInstance("b", path)
    try:
        assert f3.fmi == 3 and f3.md.coSimulation.modelIdentifier == ident
        ports2 = {n: (v.causality, v.kind, v.unit) for n, v in f2.variables.items()}
        ports3 = {n: (v.causality, v.kind, v.unit) for n, v in f3.variables.items() if n != "time"}
        assert ports3 == ports2
        assert f3.feedthrough == f2.feedthrough
        # SI units declared: on all but the dimensionless gain of a small FMU, on > 5 ports of a larger one
        assert sum(1 for u in ports3.values() if u[2]) >= min(6, len(ports3) - 1)
    finally:
        f2.close()
        f3.close()


@pytest.mark.slow
def test_hammer_with_fmi3_fmus_is_identical_to_fmi2(tmp_path, fmu_dir, fmu3_dir):
    """FMI 2.0 and 3.0 builds in one process (distinct entry modules): bit-identical runs."""
    (tmp_path / "f2.toml").write_text(hammer(False))
    swap = {
        n: fmu3_dir / f"{m}.fmu"
        for n, m in (("rotor", "AmbRotor"), ("actuator", "AmbActuator"), ("controller", "AmbController"))
    }
    (tmp_path / "f3.toml").write_text(hammer(False, swap))
    res2, rec2 = simulate(tmp_path / "f2.toml", fmu_dir)
    res3, rec3 = simulate(tmp_path / "f3.toml", fmu_dir)
    assert res2.status == res3.status == "ok"
    for inst, names in (("rotor", [f"y_{c}" for c in CH]), ("actuator", [f"i_up_{c}" for c in CH])):
        for v in names:
            np.testing.assert_array_equal(rec3[inst][v], rec2[inst][v])
    assert np.max(np.abs(rec2["rotor"]["y_1x"])) > 100e-6


@pytest.mark.slow
def test_cli_swap_one_component_for_its_fmi3_build(tmp_path, fmu_dir, fmu3_dir):
    (tmp_path / "r.toml").write_text(hammer(True, stop=0.01))
    out2, out3 = tmp_path / "a.mcap", tmp_path / "b.mcap"
    assert cli("run", str(tmp_path / "r.toml"), "-o", str(out2)).returncode == 0
    r = cli("run", str(tmp_path / "r.toml"), "-o", str(out3), "--swap", f"controller={fmu3_dir / 'AmbController.fmu'}")
    assert r.returncode == 0, r.stderr
    a, b = read_signals(out2), read_signals(out3)
    for c in CH:
        np.testing.assert_array_equal(a["/rotor"][f"y_{c}"], b["/rotor"][f"y_{c}"])
    bad = cli("run", str(tmp_path / "r.toml"), "--swap", f"controler={fmu3_dir / 'AmbController.fmu'}")
    assert bad.returncode == 2 and "no instance named 'controler'; did you mean controller?" in bad.stderr


@pytest.mark.slow
def test_fmi3_fmus_in_ecos_match_ours(tmp_path, fmu_dir, fmu3_dir):
    swap = {
        n: fmu3_dir / f"{m}.fmu"
        for n, m in (("rotor", "AmbRotor"), ("actuator", "AmbActuator"), ("controller", "AmbController"))
    }
    (tmp_path / "j.toml").write_text(hammer(True, swap, coupling="jacobi"))
    r = cli("export-ssp", str(tmp_path / "j.toml"), "-o", str(tmp_path / "h3.ssp"))
    assert r.returncode == 0, r.stderr
    res, ours = simulate(tmp_path / "j.toml", fmu_dir)
    n = 3000
    out = run_ecos(tmp_path / "h3.ssp", 1e-5, n, [("rotor", f"y_{c}") for c in CH], PULSE)
    peak = max(np.max(np.abs(ours["rotor"][f"y_{c}"])) for c in CH)
    err = max(np.max(np.abs(out[("rotor", f"y_{c}")] - ours["rotor"][f"y_{c}"][1 : n + 1])) for c in CH)
    assert peak > 50e-6 and err / peak < 1e-9


@pytest.mark.slow
def test_cli_run_with_our_fmi3_fmus(tmp_path, fmu_dir, fmu3_dir):
    """``amb-cosim run --fmi 3`` uses the FMI 3.0 build for our components: same recording."""
    (tmp_path / "r.toml").write_text(hammer(False, stop=0.01))
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    assert cli("run", str(tmp_path / "r.toml"), "-o", str(a)).returncode == 0
    r = cli("run", str(tmp_path / "r.toml"), "-o", str(b), "--fmi", "3")
    assert r.returncode == 0 and "building" not in r.stdout, r.stdout + r.stderr  # the fixture's build is current
    sa, sb = read_signals(a), read_signals(b)
    for c in CH:
        np.testing.assert_array_equal(sa["/rotor"][f"y_{c}"], sb["/rotor"][f"y_{c}"])
        np.testing.assert_array_equal(sa["/actuator"][f"i_up_{c}"], sb["/actuator"][f"i_up_{c}"])
    used = {p: json.loads(info(p)["metadata"]["run"]["fmus"]) for p in (a, b)}
    assert {v["fmiVersion"] for v in used[a].values()} == {"2.0"}
    assert {v["fmiVersion"] for v in used[b].values()} == {"3.0"}
    assert all(Path(v["path"]).parent == fmu3_dir for v in used[b].values())
