"""`amb-cosim run --live`: the run served over the Foxglove WebSocket protocol while it steps.

Foxglove's own protocol client (@foxglove/ws-protocol, under Node) subscribes as the app does and
decodes with the viewer's ros2msg decoders; a slow client (the `websockets` package's) shows
that the run does not wait for it and that what it loses is counted.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from amb_cosim.orchestrator.engine.observe.live import parse_address
from amb_cosim.orchestrator.engine.observe.mcap_log import ros2_field_names
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import LANTTO, cli

URL = re.compile(r"live view\s+(ws://127\.0\.0\.1:(\d+))")
CLIENT = re.compile(r"^\s+(\S+:\d+)\s+(\d+) message\(s\) sent, (\d+) dropped.*\[(.*)\]$", re.M)


def start_live_run(out: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    """Start the shipped hammer with ``--live :0 --live-wait 120`` (any free port; stepping
    starts once a client subscribes); returns the process and the URL it printed."""
    exe = Path(sys.executable).with_name("amb-cosim")
    p = subprocess.Popen(
        [str(exe), "run", str(LANTTO / "hammer.toml"), "--native", "-o", str(out), "-q"]
        + ["--live", ":0", "--live-wait", "120", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=out.parent,
        env=os.environ.copy(),
    )
    assert p.stderr is not None
    for line in p.stderr:
        m = URL.search(line)
        if m:
            return p, m.group(1)
    raise AssertionError(f"no live view address printed; exit {p.wait()}: {p.stdout.read() if p.stdout else ''}")


def clients(summary: str) -> list[tuple[str, int, int, str]]:
    """The summary's client lines: (address, sent, dropped, topics)."""
    return [(a, int(s), int(d), t) for a, s, d, t in CLIENT.findall(summary)]


def recorded(out: Path, topic: str) -> tuple[list[str], np.ndarray]:
    """A topic's field names and values (points x fields) as the recording holds them."""
    sig = read_signals(out)[topic]
    return list(sig), np.column_stack(list(sig.values()))


@pytest.mark.slow
@pytest.mark.parametrize("loop", ["compiled", "python"])
def test_foxglove_client_watches_the_hammer(tmp_path, fmu_cache, loop):
    """Foxglove's protocol client subscribes to /rotor before the first step (--live-wait) and
    decodes every message with the advertised schema: the channels, schemas and encodings are
    the recording's, every received message equals the recorded point of its timestamp, the
    time frames reach the stop time, and the hammer's peak displacement is in what it got."""
    from node_reader import LIVE_PACKAGES, live_client, node_modules

    node_modules(LIVE_PACKAGES, "live")  # installed before the run starts waiting
    out = tmp_path / "live.mcap"
    extra = ["--realtime", "0.1"] + (["--python-loop"] if loop == "python" else [])
    run, url = start_live_run(out, *extra)
    watcher = live_client(url, "/rotor")
    got, werr = watcher.communicate(timeout=300)
    summary, err = run.communicate(timeout=300)
    assert run.returncode == 0, summary + err
    assert watcher.returncode == 0, werr
    d = json.loads(got)

    assert d["serverInfo"]["op"] == "serverInfo" and "time" in d["serverInfo"]["capabilities"]
    with open(out, "rb") as f:
        s = make_reader(f).get_summary()
    assert s is not None
    file_channels = {
        c.topic: (c.message_encoding, s.schemas[c.schema_id].name, s.schemas[c.schema_id].encoding)
        for c in s.channels.values()
    }
    live_channels = {c["topic"]: (c["encoding"], c["schemaName"], c["schemaEncoding"]) for c in d["channels"]}
    assert live_channels == file_channels

    names, values = recorded(out, "/rotor")
    [(_, sent, dropped, topics)] = clients(summary)
    assert topics == "/rotor"
    assert sent + dropped == values.shape[0]  # every point of the run, sent or counted as dropped
    msgs = d["messages"]
    assert len(msgs) == sent
    assert len(msgs) > values.shape[0] // 2
    step_ns = 10_000  # the hammer's 10 us steps, every point logged
    rows = [int(m["timestamp"]) // step_ns for m in msgs]
    assert rows == sorted(rows) and len(set(rows)) == len(rows)
    fields = ros2_field_names(names)
    live = np.array([[m[f] for f in fields] for m in msgs])
    np.testing.assert_array_equal(live, values[rows])  # bit for bit, every field
    assert int(d["lastTime"]) == rows[-1] * step_ns
    i = names.index("y_1x")
    assert np.max(np.abs(live[:, i])) == np.max(np.abs(values[:, i])) > 100e-6  # the hammer's peak, 142 um


@pytest.mark.slow
def test_slow_client_loses_messages_not_the_run(tmp_path, fmu_cache):
    """A client that reads a message every 20 ms, subscribed to /rotor and /actuator before the
    first step: the run ends (recording complete) while the client has read a few hundred
    messages, and the summary accounts for every message of its subscriptions, sent or dropped."""
    from websockets.asyncio.client import connect

    out = tmp_path / "slow.mcap"
    run, url = start_live_run(out)

    async def slow_client() -> tuple[int, float]:
        async with connect(url, subprotocols=["foxglove.websocket.v1"], max_queue=4) as ws:
            ids: dict[str, int] = {}
            while not ids:
                m = json.loads(await ws.recv())
                if m["op"] == "advertise":
                    ids = {c["topic"]: c["id"] for c in m["channels"]}
            subs = [{"id": k, "channelId": ids[t]} for k, t in enumerate(["/rotor", "/actuator"])]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            n = 0
            while run.poll() is None:
                await asyncio.sleep(0.02)
                m = await asyncio.wait_for(ws.recv(), 60)
                n += isinstance(m, bytes) and m[0] == 1
            return n, time.monotonic()

    read, _ = asyncio.run(slow_client())
    summary, err = run.communicate(timeout=60)
    assert run.returncode == 0, summary + err
    [(_, sent, dropped, topics)] = clients(summary)
    assert topics == "/actuator, /rotor"
    points = read_signals(out)["/rotor"]["t"].size
    assert points == 30001  # the recording is complete
    assert sent + dropped == 2 * points
    assert dropped > 0 and "it read slower than the run" in summary
    assert read < points // 10  # the run did not wait for it


def test_live_port_taken_is_refused_before_loading(tmp_path):
    """A port another program listens on: one line, exit 2, no recording started."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = cli("run", str(LANTTO / "hammer.toml"), "-o", str(tmp_path / "x.mcap"), "--live", str(port), cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1].startswith(f"amb-cosim: error: --live: cannot listen on 127.0.0.1:{port}")
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (None, ("127.0.0.1", 8765)),
        ("", ("127.0.0.1", 8765)),
        ("9000", ("127.0.0.1", 9000)),
        (":0", ("127.0.0.1", 0)),
        ("0.0.0.0:8766", ("0.0.0.0", 8766)),
        ("localhost", ("localhost", 8765)),
        ("[::1]:9001", ("::1", 9001)),
    ],
)
def test_live_address_forms(text, expected):
    assert parse_address(text) == expected


@pytest.mark.parametrize("text", ["a:b:c", "host:99999", "[::1", "host:-1"])
def test_live_address_refused(text):
    from amb_cosim.orchestrator.engine.errors import UserError

    with pytest.raises(UserError, match="--live"):
        parse_address(text)


@pytest.mark.slow
def test_layouts_name_signals_the_recordings_have(tmp_path, fmu_cache):
    """`amb-cosim layouts`: four files; every signal of the Foxglove and the PlotJuggler layout of
    the hammer is in the shipped hammer's recording, every one of the run-up's in a short run of
    the shipped run-up (their topics and field names as the recordings publish them)."""
    import xml.etree.ElementTree as ET

    r = cli("layouts", "-o", str(tmp_path / "layouts"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = sorted(p.name for p in (tmp_path / "layouts").iterdir())
    assert files == ["hammer.foxglove.json", "hammer.plotjuggler.xml", "runup.foxglove.json", "runup.plotjuggler.xml"]

    runup = tmp_path / "runup.toml"
    text = (LANTTO / "runup_comp.toml").read_text()
    text = text.replace('system = "system_unbalance.ssd"', f'system = "{(LANTTO / "system_unbalance.ssd").as_posix()}"')
    runup.write_text(re.sub(r"(?m)^stop_time = .*$", "stop_time = 0.005", text))
    recordings = {}
    for name, run in (("hammer", LANTTO / "hammer.toml"), ("runup", runup)):
        out = tmp_path / f"{name}.mcap"
        r = cli("run", str(run), "-o", str(out), "-q", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        recordings[name] = {f"{t}/{f}" for t, sig in read_signals(out).items() for f in ros2_field_names(list(sig))}

    for name, have in recordings.items():
        fox = json.loads((tmp_path / "layouts" / f"{name}.foxglove.json").read_text())
        paths = set()
        for panel in fox["configById"].values():
            for s in panel.get("paths", []):
                paths.add(s["value"])
                paths.update([s["xValuePath"]] if "xValuePath" in s else [])
        wanted = {p.replace(".", "/", 1) for p in paths}
        assert wanted and wanted <= have, wanted - have
        xml = ET.parse(tmp_path / "layouts" / f"{name}.plotjuggler.xml").getroot()
        curves = set()
        for c in xml.iter("curve"):
            curves.update([c.get("curve_x"), c.get("curve_y")] if c.get("curve_x") else [c.get("name")])
        assert curves == wanted  # both viewers show the same signals
        assert {p["topicToRender"] for p in fox["configById"].values() if "topicToRender" in p} == {"/events"}
