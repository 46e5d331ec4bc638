"""Bad input: one clear line on stderr, exit code 2, no traceback, nothing half-written."""

import pytest

from conftest import LANTTO, cli, with_our_fmus

SSD = (LANTTO / "system.ssd").read_text()


def check(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, r.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def run_toml(system: str, extra: str = "") -> str:
    return f'system = "{system}"\nstop_time = 0.001\nstep = 1e-5\n{extra}'


def test_missing_fmu(tmp_path, fmu_dir):
    (tmp_path / "s.ssd").write_text(
        with_our_fmus(SSD.replace("resources/AmbController.fmu", "nowhere/ThirdParty.fmu"), fmu_dir, tmp_path)
    )
    (tmp_path / "r.toml").write_text(run_toml("s.ssd"))
    check(
        cli("run", str(tmp_path / "r.toml"), "-o", str(tmp_path / "o.mcap")),
        "controller",
        "FMU not found",
        "ThirdParty.fmu",
    )
    assert not (tmp_path / "o.mcap").exists()


def test_connection_to_unknown_variable(tmp_path, fmu_dir):
    (tmp_path / "s.ssd").write_text(
        with_our_fmus(SSD, fmu_dir, tmp_path).replace('endConnector="i_ref_2y"', 'endConnector="i_ref_2z"')
    )
    (tmp_path / "r.toml").write_text(run_toml("s.ssd"))
    check(cli("run", str(tmp_path / "r.toml")), "i_ref_2z", "did you mean i_ref_2y", "Its variables:", "V_max")


def test_unknown_event_kind(tmp_path, fmu_dir):
    (tmp_path / "r.toml").write_text(
        run_toml(
            (LANTTO / "system.ssd").as_posix(), '[[events]]\nkind = "hammer"\ntarget = "rotor.Fd_1x"\ntime = 0.0\n'
        )
    )
    check(cli("run", str(tmp_path / "r.toml")), "unknown event kind 'hammer'", "impulse")


def test_malformed_toml(tmp_path, fmu_dir):
    (tmp_path / "r.toml").write_text('system = "x.ssd"\nstop_time = = 1\n')
    check(cli("run", str(tmp_path / "r.toml")), "malformed TOML", "r.toml")


@pytest.mark.parametrize(
    "body,needle",
    [
        (
            '[[events]]\nkind = "impulse"\ntarget = "rotor.Fd_9x"\ntime = 0.0\namplitude = 1.0\nduration = 1e-3\n',
            "Fd_9x",
        ),
        (
            '[[events]]\nkind = "parameter"\ntarget = "actuator.i_bias"\ntime = 0.0\nvalue = 3.0\n',
            "not a tunable parameter",
        ),
        ('[log]\nvariables = { rotor = ["z_*"] }\n', "matches no numeric output"),
    ],
)
def test_bad_run_contents(tmp_path, fmu_dir, body, needle):
    (tmp_path / "r.toml").write_text(run_toml((LANTTO / "system.ssd").as_posix(), body))
    check(cli("run", str(tmp_path / "r.toml")), needle)


def test_info_on_a_missing_file(tmp_path):
    check(cli("info", str(tmp_path / "none.mcap")), "not found")


def test_system_that_is_not_an_ssp_archive(tmp_path, fmu_dir):
    (tmp_path / "broken.ssp").write_text("not a zip")
    (tmp_path / "r.toml").write_text(run_toml("broken.ssp"))
    check(cli("run", str(tmp_path / "r.toml")), "broken.ssp", "not an SSP (zip) archive")


def test_binding_to_unknown_parameter(tmp_path, fmu_dir):
    (tmp_path / "s.ssd").write_text(
        with_our_fmus(SSD, fmu_dir, tmp_path).replace(
            '<ssv:Parameter name="gravity_angle">', '<ssv:Parameter name="gravity_angel">'
        )
    )
    (tmp_path / "r.toml").write_text(run_toml("s.ssd"))
    check(cli("run", str(tmp_path / "r.toml")), "'rotor'", "gravity_angel", "did you mean gravity_angle")


@pytest.mark.parametrize("value", ["<ssv:Boolean/>", "<ssv:String/>", '<ssv:Real value="x"/>'])
def test_a_parameter_value_without_a_value_is_one_line(tmp_path, fmu_dir, value):
    """An ``ssv:`` value element without its value attribute (a Boolean was a traceback, a String
    silently the text 'None')."""
    (tmp_path / "s.ssd").write_text(with_our_fmus(SSD, fmu_dir, tmp_path).replace('<ssv:Real value="-90.0"/>', value))
    (tmp_path / "r.toml").write_text(run_toml("s.ssd"))
    tag = value.split(":")[1].split()[0].rstrip("/>")
    check(cli("run", str(tmp_path / "r.toml")), "'gravity_angle'", f"ssv:{tag}")


def test_a_machine_toml_that_is_not_utf8_is_one_line(tmp_path):
    (tmp_path / "machine.toml").write_bytes(b'name = "\xff\xfe"\n')
    check(cli("build", "--machine", str(tmp_path)), "machine.toml", "malformed TOML")


def test_bad_speeds_and_seeds_are_one_line(tmp_path):
    from amb_cosim.models import DATA

    check(
        cli("rotor-fem", str(DATA / "shafts" / "compressor.toml"), "-o", str(tmp_path / "m"), "--speed", "nan"),
        "--speed",
    )
    check(cli("analyze", str(LANTTO / "hammer.toml"), "--speeds", "0,nan"), "--speeds")
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'run = "{(LANTTO / "hammer.toml").as_posix()}"\nmode = "random"\nn = 2\nseed = -1\n'
        '[parameters]\n"controller.gain" = { from = 0.5, to = 1.5 }\n'
    )
    check(cli("sweep", str(sweep), "-o", str(tmp_path / "out")), "seed")


def test_a_figure_that_cannot_be_written_is_one_line(tmp_path, fmu_dir):
    out = tmp_path / "r.mcap"
    (tmp_path / "s.ssd").write_text(with_our_fmus(SSD, fmu_dir, tmp_path))
    (tmp_path / "r.toml").write_text(run_toml("s.ssd"))
    assert cli("run", str(tmp_path / "r.toml"), "-o", str(out), "-q").returncode == 0
    check(cli("plot", str(out), "-o", "/proc/x.png"), "/proc/x.png")


def test_design_files_that_are_not_toml_or_npz_are_one_line(tmp_path):
    """A .toml design that is not UTF-8 and an .npz that is no archive of arrays (each was a
    traceback): one line, and never the advice to unpickle the file."""
    latin = tmp_path / "d.toml"
    latin.write_bytes(b'[ss]\nA = "caf\xe9"\n')
    check(cli("export-controller", str(latin), "-o", str(tmp_path / "x.fmu")), "d.toml", "malformed TOML")
    npz = tmp_path / "d.npz"
    npz.write_bytes(bytes(range(256)))
    r = cli("export-controller", str(npz), "-o", str(tmp_path / "x.fmu"))
    check(r, "d.npz", "not an .npz archive of arrays")
    assert "pickle" not in r.stderr, r.stderr
    assert not (tmp_path / "x.fmu").exists()


def test_what_the_property_tests_found_at_scale_4_is_one_line(tmp_path):
    """A key holding a newline (machine.toml, a sweep file), a shaft 10^77 m thick (an
    OverflowError in the beam formulas) and ``recover -o ''``: each one line (each was a message
    over two lines or a traceback)."""
    import shutil
    import tomllib

    import tomli_w

    from amb_cosim.models import DATA

    m = tmp_path / "m"
    shutil.copytree(LANTTO, m)
    doc = tomllib.loads((LANTTO / "machine.toml").read_text())
    doc["data"]["\n"] = False
    (m / "machine.toml").write_text(tomli_w.dumps(doc))
    check(cli("build", "--machine", str(m)), 'data."\\n"')
    doc = tomllib.loads((LANTTO / "sweeps" / "gain.toml").read_text())
    doc["\n"] = False
    sweep = m / "sweeps" / "odd.toml"
    sweep.write_text(tomli_w.dumps(doc))
    check(cli("sweep", str(sweep), "-o", str(tmp_path / "s")), '"\\n"')
    shaft = tmp_path / "thick.toml"
    shaft.write_text(
        (DATA / "shafts" / "compressor.toml").read_text().replace("outer_diameter = 0.083", "outer_diameter = 1e77", 1)
    )
    check(cli("rotor-fem", str(shaft), "-o", str(tmp_path / "f")), "outer_diameter")
    check(cli("recover", str(shaft), "-o", ""), "give the name of the file to write")


@pytest.mark.parametrize("vmax", ["nan", "inf", "150,-1", "0"])
def test_describe_voltages_that_are_not_positive_finite_are_one_line(tmp_path, vmax):
    check(cli("describe", "--vmax", vmax, "-o", str(tmp_path / "d")), "--vmax voltages must be positive finite")
