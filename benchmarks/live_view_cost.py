"""What the live view costs the loop: the shipped hammer recorded, with and without viewers.

The shipped hammer (models/lantto/hammer.toml: 0.3 s at 10 us, native FMUs, compiled loop,
every output recorded), unpaced, in one process, the best of ``--repeat``:

* ``recorded``: as ``amb-cosim run`` records it (MCAP recorder, flag events, run statistics);
* ``live, no viewer``: the same with the live view serving (:class:`LiveView`) and no client;
* ``live, fast viewer``: a client in another process subscribed to every channel before the first
  step, reading as fast as it can (the ``websockets`` package's client);
* ``live, slow viewer``: the same client sleeping 1 ms after every message.

Prints microseconds per point of the run (stepping and the observers' work, from the first step
to the last: a viewer subscribes while the live view waits before the first step, and the
viewers' two seconds to catch up come after the last), the ratios to ``recorded``,
and what each viewer was sent and lost. The run never waits for a viewer: a slow one loses the
oldest messages queued for it, counted.

    python benchmarks/live_view_cost.py [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from amb_cosim import models
from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
from amb_cosim.orchestrator.amb.runtime.our_fmus import ensure
from amb_cosim.orchestrator.cli.main import exit_after
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.observe.live import LiveView
from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
from amb_cosim.orchestrator.engine.run import load

VIEWER = r"""
import asyncio, json, sys, time
from websockets.asyncio.client import connect

async def main(url, pause):
    async with connect(url, subprotocols=["foxglove.websocket.v1"], max_queue=16) as ws:
        ids = []
        while not ids:
            m = json.loads(await ws.recv())
            if m["op"] == "advertise":
                ids = [c["id"] for c in m["channels"]]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c} for i, c in enumerate(ids)]}))
        n = 0
        try:
            async for m in ws:
                n += isinstance(m, bytes) and m[0] == 1
                if pause:
                    await asyncio.sleep(pause)
        except Exception:
            pass
    print(n)

asyncio.run(main(sys.argv[1], float(sys.argv[2])))
"""


def hammer(tmp: Path, viewer: float | None, live: bool) -> tuple[float, int, list]:
    """(wall time of the run [s], points, the viewers' figures) of one recorded shipped-hammer run."""
    cfg = read_run(models.SHIPPED / "hammer.toml")
    ext = amb_extensions(native=True)
    sim = load(cfg, extensions=ext)
    view = LiveView(":0", wait=60.0 if viewer is not None else None, stream=None) if live else None
    client = None
    if view is not None and viewer is not None:
        client = subprocess.Popen(
            [sys.executable, "-c", VIEWER, view.url, str(viewer)], stdout=subprocess.PIPE, text=True
        )
    observers = [McapRecorder(tmp / "run.mcap"), *ext.observers(), *([view] if view else [])]
    try:
        res = sim.run(observers)  # its wall time: the stepping with the observers' work, after they started
    finally:
        sim.system.close()
        if view is not None:
            view.close()
    if client is not None:
        client.communicate(timeout=60)
    assert res.status == "ok" and sim.loop == "compiled", (res.message, sim.loop)
    return res.wall_time, res.steps + 1, view.figures()["live"]["clients"] if view else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per variant, interleaved; the best is printed")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="one short repeat at a small size, for CI: the figures are printed, not settled",
    )
    a = ap.parse_args()
    if a.quick:
        a.repeat = 1
    ensure(models.machine(models.SHIPPED), ["AmbRotor", "AmbActuator", "AmbController"], native=True)
    variants = {
        "recorded": (None, False),
        "live, no viewer": (None, True),
        "live, fast viewer": (0.0, True),
        "live, slow viewer": (1e-3, True),
    }
    best: dict[str, float] = {}
    seen: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.repeat):
            for key, (viewer, live) in variants.items():
                wall, points, clients = hammer(Path(tmp), viewer, live)
                if wall < best.get(key, float("inf")):
                    best[key], seen[key] = wall, clients
    us = {k: v / points * 1e6 for k, v in best.items()}
    print(f"the shipped hammer recorded: {points} points, best of {a.repeat}")
    for k in variants:
        got = "".join(f"; viewer: {c['sent']} messages sent, {c['dropped']} dropped" for c in seen[k])
        print(f"  {k:<20}{us[k]:>8.2f} us/point  {us[k] / us['recorded']:5.2f} x recorded{got}")


if __name__ == "__main__":
    exit_after(main)  # (no interpreter finalization: see exit_after)
