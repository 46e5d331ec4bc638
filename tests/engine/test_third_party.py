"""Third-party FMUs (Modelica Reference FMUs, FMI 2.0 and 3.0) in our orchestrator."""

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.errors import UserError
from amb_cosim.orchestrator.engine.readback.readback import read_signals
from amb_cosim.orchestrator.engine.run import load

from conftest import LANTTO, cli, hammer_toml, simulate, with_our_fmus
from reference_fmus import reference_fmus
from systems import inside, small_system


@pytest.fixture(scope="module")
def refs():
    return reference_fmus()


def test_stair_integer_output_is_logged_and_connected(tmp_path, refs, fmu_dir):
    """Stair 3.0's Int32 counter feeds Feedthrough 2.0's Integer input; both land in the MCAP."""
    small_system(
        tmp_path,
        "s",
        {"stair": refs["Stair_3.0"], "ft": refs["Feedthrough_2.0"]},
        [("stair.counter", "ft.Int32_input")],
        params={"ft": {"String_parameter": "from the ssd"}},
    )
    (tmp_path / "s.toml").write_text(
        'system = "s.ssd"\nstop_time = 10.0\nstep = 0.2\n'
        '[log]\nvariables = { stair = ["counter"], ft = ["Int32_output", "Boolean_output"] }\n'
    )
    out = tmp_path / "s.mcap"
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    ch = read_signals(out)
    counter = np.asarray(ch["/stair"]["counter"])
    ref = simulate_fmu(str(refs["Stair_3.0"]), stop_time=10.0, step_size=0.2, output_interval=0.2, output=["counter"])
    np.testing.assert_array_equal(ch["/stair"]["t"], ref["time"])
    np.testing.assert_array_equal(counter, ref["counter"])
    assert counter[0] == 1 and counter[-1] == 11  # counts the seconds
    np.testing.assert_array_equal(ch["/ft"]["Int32_output"], counter)  # same communication point
    np.testing.assert_array_equal(ch["/ft"]["Boolean_output"], 0)
    sim = load(read_run(tmp_path / "s.toml"))  # the bare engine: no AMB extensions needed
    try:
        assert sim.system.instances["ft"].get_value("String_parameter") == "from the ssd"
    finally:
        sim.system.close()


def with_units(src, dst, unit_in: str, unit_out: str, defs: str):
    """A copy of Feedthrough 2.0 whose Float64 input/output carry ``unit_in``/``unit_out``."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            data = z.read(n)
            if n == "modelDescription.xml":
                md = data.decode()
                md = re.sub(r'(name="Float64_continuous_input"[^>]*>\s*<Real start="0")', rf'\1 unit="{unit_in}"', md)
                md = re.sub(r'(name="Float64_continuous_output"[^>]*>\s*<Real)', rf'\1 unit="{unit_out}"', md)
                md = md.replace("<TypeDefinitions>", f"<UnitDefinitions>{defs}</UnitDefinitions>\n<TypeDefinitions>")
                data = md.encode()
            out.writestr(n, data)
    return dst


def loop_with_ft(tmp_path, fmu_dir, ft_paths: dict, name: str) -> Path:
    """The Lantto system with FMU ft_<c> between controller.i_ref_<c> and actuator.i_ref_<c>."""
    ssd = with_our_fmus((LANTTO / "system.ssd").read_text(), fmu_dir, tmp_path)
    comps = "".join(
        f'      <ssd:Component name="ft_{c}" source="{inside(Path(f), tmp_path, c).as_posix()}"/>\n'
        for c, f in ft_paths.items()
    )
    ssd = ssd.replace("    </ssd:Elements>", comps + "    </ssd:Elements>")
    for c in ft_paths:
        ssd = ssd.replace(
            f'<ssd:Connection startElement="controller" startConnector="i_ref_{c}" endElement="actuator" endConnector="i_ref_{c}"/>',
            f'<ssd:Connection startElement="controller" startConnector="i_ref_{c}" endElement="ft_{c}" endConnector="Float64_continuous_input"/>'
            f'<ssd:Connection startElement="ft_{c}" startConnector="Float64_continuous_output" endElement="actuator" endConnector="i_ref_{c}"/>',
        )
    p = tmp_path / f"{name}.ssd"
    p.write_text(ssd)
    return p


MILLI = '<Unit name="mA"><BaseUnit A="1" factor="0.001"/></Unit>'


def test_unit_conversion_between_same_dimension(tmp_path, refs, fmu_dir):
    """A -> mA -> A through a Feedthrough declared in mA: the loop is unchanged to rounding."""
    ft = with_units(refs["Feedthrough_2.0"], tmp_path / "ft_mA.fmu", "mA", "mA", MILLI)
    loop_with_ft(tmp_path, fmu_dir, {c: ft for c in ("1x", "2x", "1y", "2y")}, "ma")
    (tmp_path / "ma.toml").write_text(
        hammer_toml(
            "ma.ssd",
            stop=0.02,
            log={"ft_1x": ["Float64_continuous_output"], "controller": ["i_ref_1x"], "rotor": ["y_*"]},
        )
    )
    (tmp_path / "plain.toml").write_text(hammer_toml(stop=0.02, log={"rotor": ["y_*"]}))
    res_ma, rec_ma = simulate(tmp_path / "ma.toml", fmu_dir)
    res, rec = simulate(tmp_path / "plain.toml", fmu_dir)
    assert res_ma.status == "ok" and res.status == "ok"
    # inside the Feedthrough the current is in mA
    np.testing.assert_allclose(
        rec_ma["ft_1x"]["Float64_continuous_output"], 1000 * rec_ma["controller"]["i_ref_1x"], rtol=1e-15
    )
    peak = np.max(np.abs(rec["rotor"]["y_1x"]))
    for c in ("y_1x", "y_2x", "y_1y", "y_2y"):
        np.testing.assert_allclose(rec_ma["rotor"][c], rec["rotor"][c], rtol=0, atol=1e-12 * peak)


@pytest.mark.parametrize(
    "unit, defs, needle",
    [
        ("V", '<Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>', "different dimensions"),
        ("mA", "", "no BaseUnit definition"),
    ],
)
def test_unit_mismatch_is_refused_naming_both_ends(tmp_path, refs, fmu_dir, unit, defs, needle):
    ft = with_units(refs["Feedthrough_2.0"], tmp_path / "ft_bad.fmu", unit, unit, defs)
    loop_with_ft(tmp_path, fmu_dir, {"1x": ft}, "bad")
    (tmp_path / "bad.toml").write_text('system = "bad.ssd"\nstop_time = 0.01\nstep = 1e-5\n')
    r = cli("run", str(tmp_path / "bad.toml"), "-o", str(tmp_path / "bad.mcap"))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    for n in (needle, "controller.i_ref_1x [A]", f"ft_1x.Float64_continuous_input [{unit}]"):
        assert n in r.stderr, r.stderr


def test_type_mismatch_is_refused(tmp_path, refs, fmu_dir):
    small_system(
        tmp_path,
        "t",
        {"stair": refs["Stair_2.0"], "ft": refs["Feedthrough_3.0"]},
        [("stair.counter", "ft.Float64_continuous_input")],
    )
    with pytest.raises(
        UserError, match="type Integer of stair.counter does not match Float64 of ft.Float64_continuous_input"
    ):
        load(read_run_text(tmp_path, "t.ssd"))


def read_run_text(tmp_path, ssd: str):
    (tmp_path / "r.toml").write_text(f'system = "{ssd}"\nstop_time = 1.0\nstep = 0.1\n')
    return read_run(tmp_path / "r.toml")


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_feedthrough_in_the_loop_leaves_the_hammer_unchanged(tmp_path, refs, fmu_dir, version):
    """Four Reference Feedthrough FMUs between controller and actuator: bit-identical response."""
    loop_with_ft(tmp_path, fmu_dir, {c: refs[f"Feedthrough_{version}"] for c in ("1x", "2x", "1y", "2y")}, "ft")
    (tmp_path / "ft.toml").write_text(hammer_toml("ft.ssd", log={"rotor": ["y_*"]}))
    (tmp_path / "plain.toml").write_text(hammer_toml(log={"rotor": ["y_*"]}))
    res_ft, rec_ft = simulate(tmp_path / "ft.toml", fmu_dir)
    res, rec = simulate(tmp_path / "plain.toml", fmu_dir)
    assert res_ft.status == "ok" and res.status == "ok"
    for c in ("y_1x", "y_2x", "y_1y", "y_2y"):
        np.testing.assert_array_equal(rec_ft["rotor"][c], rec["rotor"][c])
    assert np.max(np.abs(rec["rotor"]["y_1x"])) > 50e-6


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_a_failing_initialization_is_one_line_with_the_fmus_message(tmp_path, refs, fmu_dir, fmi):
    """Resource as shipped in the fmpy wheel has no resources/ folder: its exitInitializationMode
    fails (fmpy fails on it too). Exit 3 and one line naming the component, the call and the FMU's
    own message; no traceback."""
    small_system(tmp_path, "r", {"resource": refs[f"Resource_{fmi}"]})
    (tmp_path / "r.toml").write_text('system = "r.ssd"\nstop_time = 1.0\nstep = 0.1\n')
    r = cli("run", str(tmp_path / "r.toml"), "-o", str(tmp_path / "r.mcap"))
    assert r.returncode == 3 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "component 'resource': exitInitializationMode failed: Failed to open resource file" in r.stderr
