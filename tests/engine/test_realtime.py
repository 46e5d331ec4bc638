"""Real-time pacing (`amb-cosim run --realtime [FACTOR]`, run-file key `realtime`): a run paced
to wall-clock time takes its simulated time / FACTOR and reports no overrun; one that cannot
keep up counts its overruns, warns once, and says so in the summary and the MCAP's metadata."""

import json

from mcap.reader import make_reader

from conftest import cli
from reference_fmus import reference_fmus
from systems import inside

SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="d">
  <ssd:System name="d"><ssd:Elements><ssd:Component name="dahlquist" source="{fmu}"/></ssd:Elements></ssd:System>
</ssd:SystemStructureDescription>"""


def dahlquist(tmp_path, body: str):
    (tmp_path / "d.ssd").write_text(SSD.format(fmu=inside(reference_fmus()["Dahlquist_2.0"], tmp_path, "d").as_posix()))
    run = tmp_path / "d.toml"
    run.write_text('system = "d.ssd"\nstep = 1e-3\n' + body)
    return run


def summary_metadata(mcap) -> dict:
    with open(mcap, "rb") as f:
        for rec in make_reader(f).iter_metadata():
            if rec.name == "summary":
                return dict(rec.metadata)
    raise AssertionError("no summary metadata")


def events(mcap) -> list[str]:
    with open(mcap, "rb") as f:
        return [json.loads(m.data)["message"] for _, _, m in make_reader(f).iter_messages(topics=["/events"])]


def test_a_paced_run_takes_its_time(tmp_path):
    """2 s at 1 ms steps, factor 1: the run cannot end before 2 s of wall time have passed (a
    lower bound no other load on the machine can break; how closely pacing follows the clock is
    measured in benchmarks/pacing_accuracy.py), and the summary, the MCAP's metadata and its
    events agree on the overruns counted."""
    out = tmp_path / "rt.mcap"
    r = cli("run", str(dahlquist(tmp_path, "stop_time = 2.0\n")), "-o", str(out), "--realtime")
    assert r.returncode == 0, r.stderr
    meta = summary_metadata(out)
    assert float(meta["wall_time"]) >= 2.0 * (1 - 1e-3), meta
    assert meta["realtime"] == "1.0" and meta["steps"] == "2000", meta
    assert f"real time        paced x1: {meta['overruns']} overrun(s)" in r.stdout
    assert "python (real-time pacing x1)" in r.stdout
    late = [e for e in events(out) if "cannot keep up" in e]
    assert len(late) == (1 if int(meta["overruns"]) else 0), late


def test_a_run_that_cannot_keep_up_counts_its_overruns(tmp_path):
    """Factor 1000 asks for 2000 points in 2 ms: overruns counted with the worst lateness, one
    warning (on stderr and /events), the run itself complete."""
    out = tmp_path / "late.mcap"
    r = cli("run", str(dahlquist(tmp_path, "stop_time = 2.0\n")), "-o", str(out), "--realtime", "1000")
    assert r.returncode == 0, r.stderr
    meta = summary_metadata(out)
    assert int(meta["overruns"]) > 100 and float(meta["worst_lateness"]) > 5e-3 and meta["steps"] == "2000"
    warned = [e for e in events(out) if "cannot keep up" in e]
    assert len(warned) == 1 and warned[0].startswith("real time x1000: the run cannot keep up")
    assert r.stderr.count("amb-cosim: warning: real time x1000: the run cannot keep up") == 1, r.stderr
    assert f"paced x1000: {meta['overruns']} overrun(s), worst" in r.stdout


def test_the_run_file_key_and_bad_factors(tmp_path):
    """`realtime = 2.0` in the run file: 1 s simulated in no less than 0.5 s; a factor <= 0 is one
    line, exit 2."""
    out = tmp_path / "k.mcap"
    r = cli("run", str(dahlquist(tmp_path, "stop_time = 1.0\nrealtime = 2.0\n")), "-o", str(out))
    assert r.returncode == 0, r.stderr
    meta = summary_metadata(out)
    assert float(meta["wall_time"]) >= 0.5 * (1 - 1e-3) and meta["realtime"] == "2.0", meta
    r = cli("run", str(dahlquist(tmp_path, "stop_time = 1.0\n")), "-o", str(out), "--realtime", "0")
    assert r.returncode == 2 and "--realtime takes a positive factor" in r.stderr
    r = cli("run", str(dahlquist(tmp_path, "stop_time = 1.0\nrealtime = -1.0\n")), "-o", str(out))
    assert r.returncode == 2 and "realtime" in r.stderr
