"""Unfinished recordings: a SIGKILLed run and files cut at random offsets. info/plot/sync say so
in one line and point to ``recover``; ``recover`` writes a valid indexed file with every complete
chunk, whose messages are exactly the first messages of the complete run."""

import random

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.readback.readback import info, read_signals

from conftest import LANTTO, cli, kill_paced_hammer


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
    full, _ = complete_and_killed
    data = full.read_bytes()
    rng = random.Random(7)
    a = read_signals(full)["/rotor"]
    for i, cut in enumerate(sorted(rng.randrange(0, len(data)) for _ in range(40))):
        broken = tmp_path / f"cut_{i}.mcap"
        broken.write_bytes(data[:cut])
        r = cli("info", str(broken))
        assert r.returncode == 2 and "Traceback" not in r.stderr and "recover" in r.stderr, (cut, r.stderr)
        fixed = tmp_path / f"fixed_{i}.mcap"
        r = cli("recover", str(broken), "-o", str(fixed))
        assert "Traceback" not in r.stderr, (cut, r.stderr)
        if r.returncode == 0:
            b = read_signals(fixed).get("/rotor", {"t": np.array([])})
            n = b["t"].size
            np.testing.assert_array_equal(b["t"], a["t"][:n])
        else:
            assert r.returncode == 2 and "nothing recoverable" in r.stderr, (cut, r.stderr)
