"""Unfinished recordings: a SIGKILLed run and files cut at random offsets. info/plot/sync say so
in one line and point to ``recover``; ``recover`` writes a valid indexed file with every complete
chunk, whose messages are exactly the first messages of the complete run."""

import random
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.readback.readback import info, read_signals

from conftest import LANTTO, cli, command, kill_paced_hammer

#: (on one worker: they share the complete and the killed run)
pytestmark = pytest.mark.xdist_group("recover")


@pytest.fixture(scope="module")
def complete_and_killed(tmp_path_factory, fmu_dir):
    d = tmp_path_factory.mktemp("killed")
    full = d / "full.mcap"
    assert cli("run", str(LANTTO / "hammer.toml"), "-o", str(full), "-q").returncode == 0
    killed = d / "killed.mcap"
    kill_paced_hammer(killed, d, min_bytes=300_000)  # a few chunks on disk
    return full, killed


@pytest.mark.slow
def test_a_killed_run_is_recovered(complete_and_killed, tmp_path):
    full, killed = complete_and_killed
    for cmd in (
        ["info", str(killed)],
        ["plot", str(killed), "-o", str(tmp_path / "p.png")],
        ["sync", str(killed), "-o", str(tmp_path / "s.png")],
    ):
        r = cli(*cmd)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert "unfinished MCAP file" in r.stderr and "amb-cosim recover" in r.stderr, r.stderr
    fixed = tmp_path / "fixed.mcap"
    r = cli("recover", str(killed), "-o", str(fixed))
    assert r.returncode == 0, r.stderr
    d = info(fixed)
    assert "recovered" in d["metadata"] and d["metadata"]["run"]["system"]
    a, b = read_signals(full)["/rotor"], read_signals(fixed)["/rotor"]
    n = b["t"].size
    assert 1000 < n < a["t"].size
    assert d["status"] == "recovered" and d["steps"] == n - 1  # the points it holds (no summary)
    r = cli("info", str(fixed))
    assert f"in {n - 1} steps" in r.stdout and "status           recovered" in r.stdout, r.stdout
    for k in ("t", "y_1x", "y_2y"):
        np.testing.assert_array_equal(b[k], a[k][:n])  # a prefix of the complete run, bit for bit
    assert cli("plot", str(fixed), "-o", str(tmp_path / "fixed.png")).returncode == 0


@pytest.mark.slow
def test_files_cut_at_random_offsets(complete_and_killed, tmp_path):
    """16 random cuts of the complete run (the property tests cut a smaller recording at 300
    more places): ``info`` refuses each in one line pointing to ``recover`` (the first cut
    through the installed command, the rest in this process: the same function), and
    ``recover`` writes a prefix of the run, or says there is nothing."""
    full, _ = complete_and_killed
    data = full.read_bytes()
    rng = random.Random(7)
    a = read_signals(full)["/rotor"]
    for i, cut in enumerate(sorted(rng.randrange(0, len(data)) for _ in range(16))):
        broken = tmp_path / f"cut_{i}.mcap"
        broken.write_bytes(data[:cut])
        run = cli if i == 0 else in_process
        r = run("info", str(broken))
        assert r.returncode == 2 and "Traceback" not in r.stderr and "recover" in r.stderr, (cut, r.stderr)
        fixed = tmp_path / f"fixed_{i}.mcap"
        r = run("recover", str(broken), "-o", str(fixed))
        assert "Traceback" not in r.stderr, (cut, r.stderr)
        if r.returncode == 0:
            b = read_signals(fixed).get("/rotor", {"t": np.array([])})
            n = b["t"].size
            np.testing.assert_array_equal(b["t"], a["t"][:n])
        else:
            assert r.returncode == 2 and "nothing recoverable" in r.stderr, (cut, r.stderr)


def in_process(*args: str) -> subprocess.CompletedProcess:
    """:func:`conftest.command` with the result :func:`conftest.cli` returns."""
    code, out, err = command(*args)
    return subprocess.CompletedProcess(args, code, out, err)


def paced_run(tmp_path, name: str, stop_time: float, realtime: float, log: str = "") -> Path:
    """A run file of the shipped hammer system, paced (``realtime`` x real time), optionally logging less."""
    run = tmp_path / f"{name}.toml"
    run.write_text(
        f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = {stop_time}\nstep = 1e-5\n'
        f'start = "levitated"\nrealtime = {realtime}\n{log}'
    )
    return run


def start(run, out, cwd, *args: str):
    exe = Path(sys.executable).with_name("amb-cosim")
    return subprocess.Popen(
        [str(exe), "run", str(run), "-o", str(out), "-q", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=cwd,
    )


@pytest.mark.slow
def test_a_slow_run_writes_a_chunk_every_second(tmp_path, fmu_dir):
    """A run logging little (one variable every 10th point, paced at 0.05 x real time: 1 MiB would
    take minutes) writes its chunk after the first point and then about every second of wall
    time. Killed once the file has grown twice after its first chunk, everything up to the last
    of them is recovered, a prefix of the run."""
    run = paced_run(tmp_path, "sparse", 10.0, 0.05, '[log]\nevery = 10\n[log.variables]\nrotor = ["y_1x"]\n')
    out = tmp_path / "sparse.mcap"
    p = start(run, out, tmp_path)
    sizes: list[int] = []
    deadline = time.time() + 120
    while time.time() < deadline and len(sizes) < 3:  # the first chunk, then two by wall time
        size = out.stat().st_size if out.is_file() else 0
        if size and (not sizes or size > sizes[-1]):
            sizes.append(size)
        time.sleep(0.02)
    p.kill()
    p.wait(timeout=60)
    assert len(sizes) == 3, sizes
    fixed = tmp_path / "fixed.mcap"
    r = cli("recover", str(out), "-o", str(fixed))
    assert r.returncode == 0, r.stderr
    y = read_signals(fixed)["/rotor"]
    assert y["t"].size > 2 and y["t"][0] == 0.0
    np.testing.assert_allclose(np.diff(y["t"]), 1e-4, rtol=1e-9)  # every 10th point, none missing


def test_a_chunk_spans_at_most_a_second_of_simulated_time(tmp_path, fmu_dir):
    """However little a run logs, a chunk never spans a second of simulated time or more: a kill
    of a fast run loses at most that much (here 3 s at 100 us logging one variable, well under
    1 MiB in all, run as fast as the machine goes)."""
    from mcap.reader import make_reader

    run = tmp_path / "long.toml"
    run.write_text(
        f'system = "{(LANTTO / "system.ssd").as_posix()}"\nstop_time = 3.0\nstep = 1e-4\n'
        '[parameters.controller]\nTs = 1e-4\n[log]\nevery = 1\n[log.variables]\nrotor = ["y_1x"]\n'
    )
    out = tmp_path / "long.mcap"
    assert cli("run", str(run), "-o", str(out), "-q").returncode == 0
    with open(out, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    spans = [(c.message_end_time - c.message_start_time) / 1e9 for c in chunks]
    assert len(chunks) >= 4 and max(spans) < 1.0, spans


@pytest.mark.slow
def test_sigkills_at_random_times_leave_recoverable_files(complete_and_killed, tmp_path):
    """SIGKILL at 8 random moments from 0.05 s to 4 s after the start of a paced hammer run
    (also while it loads, and between opening the recording and the first step), then
    ``recover``: killed before the recording was opened, no file is there; otherwise the file
    recovers to a valid one with the run's metadata and attachments, and once the run had
    started stepping, its points are a prefix of the complete run, bit for bit."""
    full, _ = complete_and_killed
    a = read_signals(full)["/rotor"]
    rng = random.Random(20)
    outcomes = []
    for i, delay in enumerate(sorted(rng.uniform(0.05, 4.0) for _ in range(8))):
        out, fixed = tmp_path / f"k{i}.mcap", tmp_path / f"k{i}.fixed.mcap"
        p = start(LANTTO / "hammer.toml", out, tmp_path, "--realtime", "0.05")
        time.sleep(delay)  # (any moment will do: whatever the process reached, the file must recover)
        p.kill()
        p.wait(timeout=60)
        if not out.exists():
            outcomes.append("loading")
            continue
        r = cli("recover", str(out), "-o", str(fixed))
        if r.returncode == 2 and out.stat().st_size < 512:  # cut inside the header's first records
            assert "nothing recoverable" in r.stderr, r.stderr
            outcomes.append("header")
            continue
        assert r.returncode == 0, (delay, r.stderr)
        d = info(fixed)
        assert d["status"] == "recovered" and d["metadata"]["run"]["system"], d
        assert "hammer.toml" in d["attachments"], d["attachments"]
        b = read_signals(fixed).get("/rotor")
        if b is None:  # killed between opening the recording and the first point
            outcomes.append("attachments")
            continue
        n = b["t"].size
        assert n >= 1
        for k in ("t", "y_1x", "y_2y"):
            np.testing.assert_array_equal(b[k], a[k][:n])
        outcomes.append("stepping")
    assert "stepping" in outcomes, outcomes  # (most kills come after the start)


def test_recover_streams(tmp_path):
    """``recover`` holds one chunk at a time: a 200 MB recording cut in its last chunk is
    recovered with a peak memory far below the file's size (the messages are random bytes, so
    the file is as large as its content)."""
    from mcap.writer import Writer

    broken = tmp_path / "big.mcap"
    rng = np.random.default_rng(0)
    with open(broken, "wb") as f:
        w = Writer(f, chunk_size=1024 * 1024)
        w.start()
        cid = w.register_channel("/data", "raw", w.register_schema("raw", "", b""))
        block = rng.integers(0, 256, 4096 * 1024, dtype=np.uint8).tobytes()
        for i in range(200 * 1024):  # 1 KiB messages, cycling through 4 MiB of random bytes
            j = (i % 4096) * 1024
            w.add_message(cid, i * 1000, block[j : j + 1024], i * 1000)
        w.finish()
    size = broken.stat().st_size
    with open(broken, "r+b") as f:
        f.truncate(size - 300_000)  # into the last chunk: no summary
    fixed = tmp_path / "fixed.mcap"
    exe = Path(sys.executable).with_name("amb-cosim")
    probe = (
        "import resource, subprocess, sys; "
        f"r = subprocess.run([{str(exe)!r}, 'recover', {str(broken)!r}, '-o', {str(fixed)!r}]); "
        "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    code, rss_kib = map(int, r.stdout.split()[-2:])
    assert code == 0, r.stderr
    assert size > 200e6 and rss_kib * 1024 < size / 2, (size, rss_kib)
    with open(fixed, "rb") as f:
        from mcap.reader import make_reader

        assert make_reader(f).get_summary().statistics.message_count > 190 * 1024
