"""Signals: SIGINT and SIGTERM sent to a running ``amb-cosim run`` at random moments (while the
FMUs load, or while stepping) stop it at a step boundary with the recording finished, the
documented exit code, an error event with the time, and no extracted FMU folder left behind."""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from amb_cosim.orchestrator.engine.readback.readback import info, read_events

from conftest import LANTTO, kill_paced_hammer

REPEATS = 8  # moments per signal, spread over loading and stepping


def run_and_signal(tmp_path: Path, sig: int, delay: float) -> tuple[subprocess.CompletedProcess, Path, Path]:
    tmp = tmp_path / f"tmp_{sig}_{delay:.3f}"
    tmp.mkdir()
    out = tmp_path / f"run_{sig}_{delay:.3f}.mcap"
    exe = Path(sys.executable).with_name("amb-cosim")
    p = subprocess.Popen(
        [str(exe), "run", str(LANTTO / "hammer.toml"), "-o", str(out), "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env={**os.environ, "TMPDIR": str(tmp)},
    )
    time.sleep(delay)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=120)
    return subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr), out, tmp


@pytest.mark.slow
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_the_run_cleanly(tmp_path, fmu_dir, sig, code):
    rng = random.Random(sig)
    name = signal.Signals(sig).name
    for delay in sorted(rng.uniform(0.3, 3.0) for _ in range(REPEATS)):
        r, out, tmp = run_and_signal(tmp_path, sig, delay)
        if r.returncode == 0 or (r.returncode == -sig and "recording  " in r.stdout):
            # the run was already over (its summary printed; the signal came while the process
            # exited, once seen in CI at 2.9995 s): nothing to stop, nothing lost
            assert info(out)["status"] == "ok"
            continue
        assert r.returncode == code, (delay, r.returncode, r.stderr)
        assert "Traceback" not in r.stderr and "Segmentation" not in r.stderr, r.stderr
        assert f"stopped by {name}" in r.stderr, r.stderr
        d = info(out)  # the file has its summary: finished
        assert d["status"] == "interrupted"
        events = [e["message"] for e in read_events(out)]
        assert any(f"stopped by {name} at t = " in e for e in events), events
        assert list(tmp.iterdir()) == [], (delay, list(tmp.iterdir()))


@pytest.mark.slow
def test_a_killed_run_leaves_its_scratch_folder_to_the_next_run(tmp_path, fmu_dir):
    """SIGKILL leaves the run's scratch folder (the unpacked FMUs) behind, since no code of ours
    runs again; the next run removes it, and removes its own when it ends."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    pid = kill_paced_hammer(tmp_path / "killed.mcap", tmp_path, min_bytes=0, env=env)  # once the recording is open
    left = [d.name for d in tmp.iterdir()]
    assert len(left) == 1 and left[0].startswith(f"amb-cosim-{pid}-"), left
    run = tmp_path / "short.toml"
    run.write_text(f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = 0.001\nstep = 1e-5\n')
    exe = Path(sys.executable).with_name("amb-cosim")
    r = subprocess.run(
        [str(exe), "run", str(run), "-o", str(tmp_path / "short.mcap"), "-q"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    assert list(tmp.iterdir()) == []
