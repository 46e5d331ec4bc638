"""A recording that cannot be written mid-run: the run stops at that step boundary with exit 4 and
one line, the FMUs are freed, no temp folder is left, and the chunks written before are recovered
as a prefix of the complete run.

The disk-full case: a file-size limit (RLIMIT_FSIZE of the child process: writes past it fail
with EFBIG, mid-run, like a disk that fills up; Python ignores SIGXFSZ), which needs no
privileges and no disk of a given size. A device as the output (``/dev/full``, whose every write
fails with ENOSPC) is refused before anything is loaded: an output is a regular file or a new one.
"""

import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.readback.readback import info, read_signals
from amb_cosim.orchestrator.engine.readback.recover import recover

from conftest import LANTTO, cli

EXE = str(Path(sys.executable).with_name("amb-cosim"))


def run_limited(tmp_path: Path, out: str, fsize: int | None = None) -> tuple[subprocess.CompletedProcess, Path]:
    tmp = tmp_path / "tmp"
    tmp.mkdir(exist_ok=True)

    def limit():
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    r = subprocess.run(
        [EXE, "run", str(LANTTO / "hammer.toml"), "-o", out, "-q"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "TMPDIR": str(tmp)},
        preexec_fn=limit,
        timeout=600,
    )
    return r, tmp


def test_a_device_as_the_output_is_refused_before_loading(tmp_path, fmu_dir):
    r, tmp = run_limited(tmp_path, "/dev/full")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert "output /dev/full is not a regular file" in lines[0] and "Traceback" not in r.stderr
    assert list(tmp.iterdir()) == []  # nothing was unpacked


@pytest.mark.slow
def test_a_file_size_limit_mid_run_leaves_a_recoverable_prefix(tmp_path, fmu_dir):
    full = tmp_path / "full.mcap"
    r, _ = run_limited(tmp_path, str(full))
    assert r.returncode == 0, r.stderr
    cut = tmp_path / "cut.mcap"
    r, tmp = run_limited(tmp_path, str(cut), fsize=3_000_000)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 4 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"output {cut}: write failed at t = " in lines[0] and "(File too large)" in lines[0], lines[0]
    assert f"amb-cosim recover {cut}" in lines[0]
    assert list(tmp.iterdir()) == []
    assert cut.stat().st_size == 3_000_000  # written up to the limit
    kept = recover(cut, tmp_path / "fixed.mcap")
    t_fail = float(lines[0].split("write failed at t = ")[1].split(" s")[0])
    a, b = read_signals(full), read_signals(tmp_path / "fixed.mcap")
    for topic in ("/rotor", "/actuator", "/controller"):
        n = b[topic]["t"].size
        assert 5000 < n and b[topic]["t"][-1] <= t_fail + 1e-12
        for k, v in b[topic].items():
            np.testing.assert_array_equal(v, a[topic][k][:n])  # bit for bit the first n samples
    assert kept["messages"] >= 3 * 5000 and info(tmp_path / "fixed.mcap")["metadata"]["recovered"]


def test_a_sweep_output_that_is_not_a_folder_is_one_line(tmp_path):
    """``sweep -o`` names a results folder: a device or a file there is one line, left as it was."""
    keep = tmp_path / "notes.txt"
    keep.write_text("mine\n")
    for out in ("/dev/full", str(keep)):
        r = cli("sweep", str(LANTTO / "sweeps" / "gain.toml"), "-o", out, "-q")
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert f"-o {out}: exists and is not a folder" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert keep.read_text() == "mine\n"
