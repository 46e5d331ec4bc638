"""The shipped hammer example through the CLI and real FMUs, and its MCAP file read back."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from amb_cosim import models
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, cli

ACT = models.load("lantto", "actuator")["supply"]
CLEARANCE = models.load("lantto", "rotor")["retainer_clearance"]


@pytest.fixture(scope="module")
def hammer(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("hammer") / "hammer.mcap"
    r = cli("run", str(LANTTO / "hammer.toml"), "-o", str(out))
    assert r.returncode == 0, r.stderr
    return out, r.stdout


#: (on one worker: its tests share the hammer run)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("hammer-e2e")]


def test_levitates_and_the_hammer_transient_decays(hammer):
    out, stdout = hammer
    s = read_signals(out)
    rot, act = s["/rotor"], s["/actuator"]
    t = rot["t"]
    peak = max(np.max(np.abs(rot[k])) for k in ("y_1x", "y_2x", "y_1y", "y_2y"))
    assert 20e-6 < peak < CLEARANCE  # a real hit, no retainer contact
    before = t < 0.01
    assert np.max(np.abs(rot["y_1x"][before])) < 1e-9  # levitated at rest before the hit
    late = t > t[-1] - 0.05
    assert np.max(np.abs(rot["y_1x"][late])) < 0.05 * peak  # decayed
    assert np.max(np.abs(rot["y_1y"])) < 1e-6  # vertical plane barely moves
    for k in ("1x", "2x", "1y", "2y"):
        for c in ("up", "dn"):
            i = act[f"i_{c}_{k}"]
            V = act[f"V_{c}_{k}"]
            assert np.all(i >= 0.0) and np.all(i <= ACT["i_max"])
            assert np.all(np.abs(V) <= ACT["V_max"] + 1e-9)
    # the weight is carried: UP coils of the y axes above bias, DOWN below
    assert act["i_up_1y"][0] > ACT["i_bias"] > act["i_dn_1y"][0]
    assert "peak displacement" in stdout and "real-time factor" in stdout


def test_mcap_reads_back_complete(hammer):
    out, _ = hammer
    with open(out, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        topics = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        assert set(topics) == {"/rotor", "/actuator", "/controller", "/events"}
        assert topics["/events"].name == "foxglove.Log"
        chans = {c.topic: c for c in summary.channels.values()}
        for tpc in ("/rotor", "/actuator", "/controller"):  # binary (cdr) by default
            assert topics[tpc].encoding == "ros2msg" and topics[tpc].name == f"amb_cosim/msg/{tpc[1:].capitalize()}"
            assert topics[tpc].data.decode().splitlines()[1].startswith("float64 t ")
            assert chans[tpc].message_encoding == "cdr" and json.loads(chans[tpc].metadata["fields"])[0] == "t"
        meta = {m.name: m.metadata for m in r.iter_metadata()}
        assert {"run", "summary"} <= set(meta)
        assert meta["run"]["system_sha256"] and meta["run"]["wall_clock_start"]
        assert meta["summary"]["status"] == "ok"
        att = {a.name for a in r.iter_attachments()}
        assert att == {"system.ssd", "hammer.toml"}
        last = -1

        def no_nan(x):
            raise AssertionError(f"non-finite JSON value {x}")

        for _schema, channel, msg in r.iter_messages(log_time_order=False):
            assert msg.log_time >= last  # non-decreasing in file order
            last = msg.log_time
            assert msg.publish_time == msg.log_time
            if channel.topic == "/events":
                json.loads(msg.data, parse_constant=no_nan)
                continue
            v = np.frombuffer(msg.data[4:], "<f8")
            assert msg.data[:4] == b"\x00\x01\x00\x00"  # CDR, little endian
            assert msg.log_time == round(v[0] * 1e9)  # simulation time, not wall clock
            assert np.all(np.isfinite(v))


def test_info_and_plot(hammer, tmp_path):
    out, stdout = hammer
    r = cli("info", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["duration"] == pytest.approx(0.3)
    assert d["status"] == "ok" and d["steps"] == 30000
    assert set(d["channels"]) == {"/rotor", "/actuator", "/controller", "/events"}
    # the summary read back equals the one printed at the end of the run
    assert f"{d['peak']['rotor.y_1x'] * 1e6:10.2f} um" in stdout
    assert any("impulse" in e for e in d["events"])
    png = tmp_path / "hammer.png"
    r = cli("plot", str(out), "-o", str(png))
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 20_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
