"""Bounds on requested work, checked before anything is allocated: a sweep of 10^8 points, a
shaft of 1500 elements, an FMU declaring 10^5 variables are each one line naming the option that
allows more; the options work. And an FMU whose member is not what its directory says is one line."""

import shutil
import struct
import time
import zipfile

from conftest import LANTTO, cli
from systems import inside

SHORT = "stop_time = 0.001\nstep = 1e-5\n"


def sweep_file(tmp_path, body: str):
    (tmp_path / "base.toml").write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n{SHORT}')
    f = tmp_path / "s.toml"
    f.write_text('run = "base.toml"\n' + body)
    return f


def test_a_sweep_of_a_hundred_million_points_is_refused_at_once(tmp_path):
    for body in (
        'mode = "random"\nn = 100000000\n[parameters]\n"controller.gain" = { from = 0.5, to = 2.0 }\n',
        '[parameters]\n"controller.gain" = { from = 0.5, to = 2.0, n = 1000000000000 }\n',
        'mode = "latin"\nn = 2001\n[parameters]\n"controller.gain" = { from = 0.5, to = 2.0 }\n'
        '[cross]\n"rotor.Omega" = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]\n'
        '"actuator.V_max" = [75.0, 100.0, 125.0, 150.0, 175.0, 200.0, 225.0, 250.0, 275.0, 300.0]\n'
        '"stop_time" = [0.001, 0.002, 0.003, 0.004, 0.005]\n',
    ):
        f = sweep_file(tmp_path, body)
        t0 = time.perf_counter()
        r = cli("sweep", str(f), "-o", str(tmp_path / "out"))
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert "points asked for, more than 1,000,000 (--max-points N allows more)" in r.stderr, r.stderr
        assert time.perf_counter() - t0 < 60  # (nothing was allocated: it took seconds, not minutes)
        assert not (tmp_path / "out").exists()


def test_max_points_sets_the_bound(tmp_path):
    f = sweep_file(tmp_path, '[parameters]\n"controller.gain" = [0.5, 1.0, 1.5]\n')
    r = cli("sweep", str(f), "-o", str(tmp_path / "out"), "--max-points", "2", "-q")
    assert r.returncode == 2 and "3 points asked for, more than 2" in r.stderr, r.stderr
    r = cli("sweep", str(f), "-o", str(tmp_path / "out"), "--max-points", "3", "-q", "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "finished         3" in r.stdout, r.stdout


def test_a_shaft_of_1500_elements_is_refused_and_max_elements_sets_the_bound(tmp_path):
    shaft = (LANTTO.parent / "shafts" / "compressor.toml").read_text()
    big = tmp_path / "big.toml"
    big.write_text(shaft.replace("n = 11\n", "n = 1500\n", 1))
    assert "n = 1500" in big.read_text()
    r = cli("rotor-fem", str(big), "-o", str(tmp_path / "m"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "elements asked for, more than 400 (--max-elements N allows more" in r.stderr, r.stderr
    assert not (tmp_path / "m").exists()
    small = LANTTO.parent / "shafts" / "compressor.toml"
    r = cli("rotor-fem", str(small), "-o", str(tmp_path / "m"), "--max-elements", "5")
    assert r.returncode == 2 and "more than 5 (--max-elements" in r.stderr, r.stderr


def many_variables_fmu(path, n: int):
    """A zip whose modelDescription declares ``n`` variables (nothing else needed: it is refused first)."""
    rows = "".join(
        f'<ScalarVariable name="v{i}" valueReference="{i}" causality="output"><Real/></ScalarVariable>'
        for i in range(n)
    )
    md = (
        '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">'
        f'<CoSimulation modelIdentifier="m"/><ModelVariables>{rows}</ModelVariables></fmiModelDescription>'
    )
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
    return path


def system_with(tmp_path, fmu, extra: str = ""):
    (tmp_path / "s.ssd").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="s">'
        f'<ssd:System name="s"><ssd:Elements><ssd:Component name="big" source="{inside(fmu, tmp_path, "big").as_posix()}"/>'
        "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>"
    )
    run = tmp_path / "r.toml"
    run.write_text(f'system = "s.ssd"\n{SHORT}{extra}')
    return run


def test_an_fmu_declaring_too_many_variables_is_refused_before_parsing(tmp_path):
    fmu = many_variables_fmu(tmp_path / "big.fmu", 100_001)
    t0 = time.perf_counter()
    r = cli("run", str(system_with(tmp_path, fmu)), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "declares 100,001 variables, more than 100,000 (the run file's max_fmu_variables" in r.stderr, r.stderr
    assert time.perf_counter() - t0 < 20  # (parsing them took about 29 s)


def test_max_fmu_variables_sets_the_bound(tmp_path, fmu_dir):
    run = system_with(tmp_path, fmu_dir / "AmbRotor.fmu", "max_fmu_variables = 10\n")
    r = cli("run", str(run), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "variables, more than 10 (the run file's max_fmu_variables" in r.stderr, r.stderr
    run = system_with(tmp_path, fmu_dir / "AmbRotor.fmu", "max_fmu_variables = 100000000\n")
    r = cli("run", str(run), "-o", str(tmp_path / "x.mcap"), "-q")
    assert r.returncode == 0, r.stderr


def test_an_fmu_whose_member_is_not_what_its_directory_says_is_one_line(tmp_path, fmu_dir):
    """A member whose CRC (as written in both of its headers) does not match its bytes: zipfile
    notices while unpacking, which is one line (it was a BadZipFile traceback)."""
    fmu = tmp_path / "AmbRotor.fmu"
    shutil.copy(fmu_dir / "AmbRotor.fmu", fmu)
    with zipfile.ZipFile(fmu) as z:
        info = next(i for i in z.infolist() if i.filename != "modelDescription.xml" and i.file_size > 100)
    data = fmu.read_bytes()
    old, new = struct.pack("<I", info.CRC), struct.pack("<I", info.CRC ^ 0x5A5A5A5A)
    assert data.count(old) >= 2
    fmu.write_bytes(data.replace(old, new))
    r = cli("run", str(system_with(tmp_path, fmu)), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "cannot unpack" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
