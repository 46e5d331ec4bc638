"""Caches that cannot be poisoned: what the tool caches runs as code (our FMUs, the compiled
stepping loop), so a cache folder that is not the user's own is refused in one line, a cached
file is used only while it has the hash stored beside it (else rebuilt), a machine name cannot
lead the cache elsewhere, and an FMU's modelIdentifier cannot name a binary outside it."""

import hashlib
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from amb_cosim.orchestrator.engine.step import fastpath

from conftest import LANTTO, cli, with_our_fmus

SHORT = "stop_time = 0.002\nstep = 1e-5\n"


def short_run(tmp_path: Path) -> Path:
    run = tmp_path / "short.toml"
    run.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\n{SHORT}')
    return run


def test_an_fmu_cache_others_can_write_is_refused(tmp_path):
    cache = tmp_path / "shared"
    cache.mkdir()
    cache.chmod(0o777)
    r = cli("build", env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "writable by other users" in r.stderr, r.stderr
    assert list(cache.iterdir()) == []  # nothing built into it, nothing run from it
    r = cli("run", str(short_run(tmp_path)), "-o", str(tmp_path / "x.mcap"), env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 2 and "writable by other users" in r.stderr, r.stderr


@pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0, reason="needs root to give a folder away")
def test_an_fmu_cache_of_another_user_is_refused(tmp_path):
    """Root running with another user's cache would run that user's FMUs and write into the folder."""
    cache = tmp_path / "theirs"
    cache.mkdir(mode=0o700)
    os.chown(cache, 12345, 12345)
    r = cli("build", env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 2 and "belongs to another user (uid 12345)" in r.stderr, r.stderr
    assert list(cache.iterdir()) == []


def test_a_new_fmu_cache_is_private(tmp_path):
    cache = tmp_path / "new" / "fmus"
    r = cli("build", env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 0, r.stderr
    assert cache.stat().st_mode & 0o777 == 0o700
    for fmu in cache.rglob("*.fmu"):
        sidecar = fmu.with_name(fmu.name + ".sha256")
        assert sidecar.read_text().strip() == hashlib.sha256(fmu.read_bytes()).hexdigest()


def test_a_damaged_cached_fmu_is_rebuilt(tmp_path):
    """One flipped byte in a cached FMU: the next run rebuilds it (it was a BadZipFile traceback)."""
    env = {"AMB_COSIM_FMU_DIR": str(tmp_path / "cache")}
    assert cli("build", env=env).returncode == 0
    (rotor,) = (tmp_path / "cache").rglob("AmbRotor.fmu")
    good = rotor.read_bytes()
    data = bytearray(good)
    data[len(data) // 2] ^= 0xFF
    rotor.write_bytes(bytes(data))
    r = cli("run", str(short_run(tmp_path)), "-o", str(tmp_path / "x.mcap"), "-q", env=env)
    assert r.returncode == 0, r.stderr
    with zipfile.ZipFile(rotor) as z:
        assert z.testzip() is None  # whole again
    assert rotor.with_name("AmbRotor.fmu.sha256").read_text().strip() == hashlib.sha256(rotor.read_bytes()).hexdigest()


PLANTED = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *f = fopen("%s", "w");
    if (f) { fputs("ran", f); fclose(f); }
}
int fp_run(void) { return 0; }
"""


def plant_library(cache_home: Path, marker: Path) -> Path:
    """A shared library with a constructor, where the compiled loop's library would be."""
    name = f"fastpath-{hashlib.sha256(fastpath.SOURCE.read_bytes()).hexdigest()[:12]}.so"
    folder = cache_home / "amb-cosim" / "engine"
    folder.mkdir(parents=True, mode=0o700)
    src = cache_home / "planted.c"
    src.write_text(PLANTED % marker.as_posix())
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, "-shared", "-fPIC", str(src), "-o", str(folder / name)], check=True)
    return folder / name


def test_a_planted_compiled_loop_is_not_loaded(tmp_path, fmu_dir):
    """A library planted under the compiled loop's name (without the hash the build stores
    beside it) is rebuilt, never loaded: its constructor does not run."""
    home, marker = tmp_path / "cache_home", tmp_path / "marker"
    lib = plant_library(home, marker)
    r = cli("run", str(short_run(tmp_path)), "-o", str(tmp_path / "x.mcap"), env={"XDG_CACHE_HOME": str(home)})
    assert r.returncode == 0, r.stderr
    assert not marker.exists()
    assert "stepping loop    compiled" in r.stdout, r.stdout
    assert lib.with_name(lib.name + ".sha256").read_text().strip() == hashlib.sha256(lib.read_bytes()).hexdigest()


def test_a_compiled_loop_cache_others_can_write_is_not_used(tmp_path, fmu_dir):
    """With the compiled loop's cache writable by others, the run goes on in the Python loop
    (and says why); nothing there is loaded."""
    home, marker = tmp_path / "cache_home", tmp_path / "marker"
    lib = plant_library(home, marker)
    lib.with_name(lib.name + ".sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    lib.parent.chmod(0o777)
    r = cli("run", str(short_run(tmp_path)), "-o", str(tmp_path / "x.mcap"), env={"XDG_CACHE_HOME": str(home)})
    assert r.returncode == 0, r.stderr
    assert not marker.exists()
    assert "stepping loop    python (the compiled loop is unavailable" in r.stdout, r.stdout
    assert "writable by other users" in r.stdout, r.stdout


def test_a_machine_name_cannot_lead_the_cache_elsewhere(tmp_path):
    folder = tmp_path / "m"
    shutil.copytree(LANTTO, folder)
    toml = folder / "machine.toml"
    toml.write_text(toml.read_text().replace('name = "lantto"', 'name = "../../../../elsewhere/x"', 1))
    assert "elsewhere" in toml.read_text()
    cache = tmp_path / "a" / "b" / "c" / "cache"
    r = cli("build", "--machine", str(folder), env={"AMB_COSIM_FMU_DIR": str(cache)})
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "name" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "a" / "elsewhere").exists()


def test_a_model_identifier_that_is_a_path_is_refused(tmp_path, fmu_dir):
    """fmpy loads binaries/<platform>/<modelIdentifier>.so: a modelIdentifier with ``../`` would
    load a library outside the FMU. It must be a C identifier (FMI 2.0/3.0)."""
    evil = tmp_path / "AmbRotor.fmu"
    with zipfile.ZipFile(fmu_dir / "AmbRotor.fmu") as src, zipfile.ZipFile(evil, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelIdentifier="AmbRotor"', b'modelIdentifier="../../../../tmp/evil"')
                assert b"../../../../tmp/evil" in data
            dst.writestr(item, data)
    ssd = (LANTTO / "system.ssd").read_text()
    ssd = ssd.replace('source="resources/AmbRotor.fmu"', f'source="{evil.as_posix()}"')
    (tmp_path / "s.ssd").write_text(with_our_fmus(ssd, fmu_dir, tmp_path))
    run = tmp_path / "r.toml"
    run.write_text(f'system = "s.ssd"\n{SHORT}')
    r = cli("run", str(run), "-o", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "modelIdentifier '../../../../tmp/evil'" in r.stderr and "not a C identifier" in r.stderr, r.stderr
