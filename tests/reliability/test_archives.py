"""Hostile archives: an FMU or SSP with a member outside its folder, a symbolic link, or a zip
bomb is refused with one line before anything is extracted; no temp folder is left."""

import stat
import zipfile

import pytest

from conftest import cli


def fmu_with(tmp_path, good_fmu, name: str, link: bool = False, size: int | None = None):
    bad = tmp_path / "Bad.fmu"
    with zipfile.ZipFile(good_fmu) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        info = zipfile.ZipInfo(name)
        if link:
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zout.writestr(info, b"/etc/passwd" if link else b"x" * (size or 1))
    return bad


@pytest.mark.parametrize(
    "member,link,needle",
    [
        ("/tmp/evil.txt", False, "member outside its folder: '/tmp/evil.txt'"),
        ("resources/../../evil.txt", False, "member outside its folder"),
        ("resources/link", True, "symbolic link member: 'resources/link'"),
    ],
)
def test_hostile_fmu_is_refused(tmp_path, fmu_dir, member, link, needle):
    bad = fmu_with(tmp_path, fmu_dir / "AmbController.fmu", member, link)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = tmp_path / "r.toml"
    from conftest import LANTTO

    run.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = 0.001\nstep = 1e-5\n')
    r = cli("run", str(run), "-o", str(tmp_path / "x.mcap"), "--swap", f"controller={bad}", env={"TMPDIR": str(tmp)})
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(tmp.iterdir()) == []
    assert not (tmp_path / "x.mcap").exists()


def test_zip_bomb_ssp_is_refused(tmp_path, monkeypatch):
    from amb_cosim.orchestrator.engine.errors import UserError
    from amb_cosim.orchestrator.engine.load import archives
    from amb_cosim.orchestrator.engine.load.ssp import read_ssd

    ssp = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", "<x/>")
        z.writestr("resources/zeros.bin", b"\0" * (3 * 1024 * 1024))  # 3 MiB that compress to ~3 kB
    monkeypatch.setattr(archives, "MAX_BYTES", 1024 * 1024)
    with pytest.raises(UserError, match="unpacks to more than"):
        read_ssd(ssp)


def test_a_missing_source_named_like_ours_is_an_error(tmp_path, fmu_dir):
    """Only `resources/AmbX.fmu` next to a machine's .ssd means "build ours"; elsewhere a
    missing file is a missing file."""
    from conftest import LANTTO

    ssd = (
        (LANTTO / "system.ssd")
        .read_text()
        .replace('source="resources/AmbController.fmu"', 'source="vendor/AmbController.fmu"')
    )
    d = tmp_path / "machine"
    d.mkdir()
    for f in LANTTO.iterdir():
        if f.suffix == ".toml":
            (d / f.name).write_text(f.read_text())
    (d / "system.ssd").write_text(ssd)
    r = cli("run", str(d / "hammer.toml"), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "FMU not found" in r.stderr and "vendor/AmbController.fmu" in r.stderr, r.stderr
