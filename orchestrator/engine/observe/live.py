"""A live view of a run: the recording's channels, schemas and messages served over the Foxglove
WebSocket protocol while the run steps (:mod:`.live_server`).

Every logged point goes to the clients subscribed to its channels as the same message the
recording holds (the same topic, schema and encoding, ``t`` and log time the simulation time);
events go to ``/events``. Points are published as they are stepped: paced by the run's
real-time factor where it has one, else as fast as the loop runs, the oldest messages of a client
that reads slower dropped and counted (the summary's ``live`` figures). With no client
subscribed, nothing is encoded.
"""

from __future__ import annotations

import json
import math
import re
import sys
from typing import Any

import numpy as np

from ..errors import UserError
from .live_server import Advertised, ClientStats, LiveServer
from .mcap_log import FOXGLOVE_LOG_SCHEMA, cdr_items, cdr_template, channel_columns, channel_schema, log_message, ns
from .observer import Observer, RunInfo, RunResult

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765


def parse_address(text: str | None) -> tuple[str, int]:
    """``HOST:PORT``, ``HOST``, ``:PORT`` or ``PORT`` (IPv6 hosts in brackets) -> (host, port);
    the defaults are 127.0.0.1 and 8765 (Foxglove's default connection); port 0: any free one."""
    if not text:
        return DEFAULT_HOST, DEFAULT_PORT
    m = re.fullmatch(r"(?:\[(?P<v6>[0-9A-Fa-f:.]+)\]|(?P<host>[^:\[\]]*))(?::(?P<port>\d+))?", text)
    if text.isdigit():
        host, port = DEFAULT_HOST, text
    elif m:
        host, port = m["v6"] or m["host"] or DEFAULT_HOST, m["port"]
    else:
        raise UserError(f"--live takes HOST:PORT, HOST, :PORT or PORT, got {text!r}")
    p = DEFAULT_PORT if port is None else int(port)
    if not 0 <= p <= 65535:
        raise UserError(f"--live: port {p} is not 0 to 65535")
    return host, p


class LiveView(Observer):
    """Serves a run to Foxglove WebSocket clients (see the module docstring).

    The server listens from construction on (so that a taken port is refused before anything is
    loaded) until :meth:`finish` or :meth:`close`. ``wait``: before the first step, wait this many
    seconds at most (``math.inf``: until one does, or ``stop`` fills) for a client to subscribe;
    ``linger`` [s]: after the run, time the clients get to take what is queued for them;
    ``backlog``: messages queued per client at most; ``stream``: where the address is printed.
    """

    def __init__(
        self,
        address: str | None = None,
        wait: float | None = None,
        linger: float = 2.0,
        backlog: int = 10000,
        stop: list[str] | None = None,
        stream: Any = sys.stderr,
    ):
        host, port = parse_address(address)
        try:
            self.server = LiveServer(host, port, backlog=backlog)
        except OSError as e:
            raise UserError(f"--live: cannot listen on {host}:{port} ({e.strerror or e})") from None
        shown = f"[{host}]" if ":" in host else host
        self.url = f"ws://{shown}:{self.server.port}"
        self.wait, self.linger, self.stop, self.stream = wait, linger, stop, stream
        self.clients: list[ClientStats] | None = None
        if stream is not None:
            print(f"live view        {self.url}  (Foxglove: Open connection, Foxglove WebSocket)", file=stream)

    def start(self, run: RunInfo) -> None:
        encoding = run.config.log_encoding
        schemas = [channel_schema(ch, encoding) for ch in run.channels]
        adverts = [
            Advertised(i + 1, c.topic, c.message_encoding, c.schema_name, c.schema.decode(), c.schema_encoding)
            for i, c in enumerate(schemas)
        ]
        self._events = len(adverts) + 1
        log_schema = json.dumps(FOXGLOVE_LOG_SCHEMA)
        adverts.append(Advertised(self._events, "/events", "json", "foxglove.Log", log_schema, "jsonschema"))
        self.server.advertise(adverts)
        self._chans: list[tuple[Any, ...]] = [
            (i + 1, c.pack, ch.buffer, ch.index, ch.extra_buffer, ch.extra_index)
            for i, (c, ch) in enumerate(zip(schemas, run.channels))
        ]
        self._layouts: list | None = None  # the cdr messages of the compiled loop's rows
        self._row_layout = run.row_layout
        if encoding == "cdr":
            self.sample_rows = self._sample_rows
        if self.wait is not None:
            limit = "" if math.isinf(self.wait) else f" (at most {self.wait:g} s)"
            if self.stream is not None:
                print(f"live view        waiting for a client to subscribe{limit}", file=self.stream)
            got = self.server.wait_for_subscriber(None if math.isinf(self.wait) else self.wait, self.stop)
            if not got and self.stream is not None and not self.stop:
                print("live view        no client subscribed; running without one", file=self.stream)

    def _watched(self) -> bool:
        return any(c.subs for c in self.server.clients)

    def sample(self, t: float, k: int) -> None:
        if not self._watched():
            return
        lt = ns(t)
        for cid, pack, buf, idx, xbuf, xidx in self._chans:
            vals = [buf[i] for i in idx] + [xbuf[i] for i in xidx]
            self.server.publish(cid, lt, pack(t, vals))

    def _sample_rows(self, ts: np.ndarray, ks: np.ndarray, rows: np.ndarray, column) -> None:
        """A block of the compiled loop: every channel's cdr messages laid out at once (as the
        recording's, :attr:`.observer.RunInfo.row_layout`)."""
        if not self._watched() or not len(ts):
            return
        if self._layouts is None:
            self._layouts = []
            for ch in self._chans:
                cols = channel_columns(column, *ch[2:])
                self._layouts.append(self._row_layout(cdr_template(cols.size), *cdr_items(0, cols), [], []))
        lts = np.rint(np.asarray(ts) * 1e9).astype(np.uint64)
        payloads = [(ch[0], layout.records(rows, ts, lts, 0)) for ch, layout in zip(self._chans, self._layouts)]
        self.server.publish_block(lts, payloads)

    def event(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        if self._watched():
            lt = ns(t)
            self.server.publish(self._events, lt, log_message(lt, level, message, origin))

    def finish(self, result: RunResult) -> None:
        self.close()

    def close(self) -> None:
        """Stop serving (after ``linger``); idempotent."""
        if self.clients is None:
            self.clients = self.server.close(self.linger)

    def figures(self) -> dict:
        """The summary's ``live``: the address and, per client, its topics, messages sent and dropped."""
        return {
            "live": {
                "url": self.url,
                "clients": [
                    {
                        "address": c.address,
                        "topics": sorted(c.topics),
                        "sent": c.sent,
                        "dropped": c.dropped,
                        "cut": c.cut,
                    }
                    for c in self.clients or []
                ],
            }
        }
