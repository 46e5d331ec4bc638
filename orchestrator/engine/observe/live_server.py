"""A Foxglove WebSocket server that never holds up its publisher.

The server speaks the Foxglove WebSocket protocol (subprotocol ``foxglove.websocket.v1``, the
``ws-protocol`` specification of Foxglove, 2023), which the Foxglove app opens with "Open
connection" and PlotJuggler with its Foxglove WebSocket client: on connecting a client receives
``serverInfo`` (capability ``time``) and ``advertise`` (every channel with its schema text); it
subscribes to channels and then receives binary message data frames (opcode 1, little-endian
uint32 subscription id, uint64 timestamp [ns], the message) and time frames (opcode 2, uint64
timestamp [ns]: the timestamp of the newest message sent to it).

The publisher (the stepping loop's thread) hands messages over without waiting: they go into an
inbox that an asyncio loop in a thread of its own empties into one queue per client, holding the
messages of the channels that client subscribed to, at most ``backlog`` of them. A client that
reads slower than the run produces loses the oldest messages queued for it, and every one is
counted (:class:`ClientStats`): a slow viewer never slows the run down, and it is told how much
it missed. The queues, not foxglove-sdk's server, because that one drops for a slow client
without saying how many.

The ``websockets`` package does the handshake, the control frames, the clients' requests and the
closing; the message data it does not send one message at a time (about 10 us of Python each,
holding the interpreter lock the stepping loop needs): a block's frames are built with numpy and
written to the connection's transport as runs of whole WebSocket frames (RFC 6455, unmasked,
unfragmented), a time frame after each run.
"""

from __future__ import annotations

import asyncio
import collections
import json
import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np

SUBPROTOCOL = "foxglove.websocket.v1"
MESSAGE_DATA, TIME = 1, 2
_DATA_HEADER = struct.Struct("<BIQ")
RUN_BYTES = 1 << 16  # frames written to a connection at once, about
HIGH_WATER = 1 << 20  # bytes a connection may hold that its client has not taken yet


def ws_header(size: int) -> bytes:
    """The header of an unmasked, unfragmented binary WebSocket frame of ``size`` bytes (RFC 6455
    Sec 5.2; a server's frames are never masked)."""
    if size < 126:
        return bytes((0x82, size))
    if size < 1 << 16:
        return bytes((0x82, 126)) + size.to_bytes(2, "big")
    return bytes((0x82, 127)) + size.to_bytes(8, "big")


_TIME = struct.Struct("<BQ")


def time_frame(t: int) -> bytes:
    """A time frame (opcode 2) of timestamp ``t`` [ns] as a WebSocket frame."""
    return ws_header(_TIME.size) + _TIME.pack(TIME, t)


@dataclass(frozen=True)
class Advertised:
    """A channel as the protocol advertises it (``schema``: the schema's text)."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema: str
    schema_encoding: str

    def json(self) -> dict:
        return {
            "id": self.id,
            "topic": self.topic,
            "encoding": self.encoding,
            "schemaName": self.schema_name,
            "schema": self.schema,
            "schemaEncoding": self.schema_encoding,
        }


@dataclass
class ClientStats:
    """What one client got: ``sent`` messages handed to its connection, ``dropped`` the messages
    of its subscriptions it lost because it read slower than the run produced them (or that were
    still queued when the server closed)."""

    address: str
    topics: set[str] = field(default_factory=set)
    sent: int = 0
    dropped: int = 0
    cut: bool = False  # the connection was cut at the end with sent messages still on their way


class _Client:
    """One connection: its subscriptions (channel id -> subscription id) and its queue of runs of
    frames: (WebSocket frames, messages in them, timestamp of the newest [ns])."""

    def __init__(self, ws, backlog: int):
        self.ws = ws
        self.subs: dict[int, int] = {}
        self.queue: collections.deque = collections.deque()
        self.queued = 0  # messages in the queue
        self.backlog = backlog
        self.wake = asyncio.Event()
        peer = getattr(ws, "remote_address", None) or ("?", 0)
        self.stats = ClientStats(address=f"{peer[0]}:{peer[1]}")

    def put(self, runs: list[tuple[bytes, int, int]]) -> None:
        """Queue runs of frames; the oldest runs dropped (and their messages counted) beyond the backlog."""
        q = self.queue
        q.extend(runs)
        self.queued += sum(n for _, n, _ in runs)
        while self.queued > self.backlog and len(q) > 1:
            _, n, _ = q.popleft()
            self.queued -= n
            self.stats.dropped += n
        self.wake.set()

    def drop_queued(self) -> None:
        """Count what is still queued as dropped (the connection ends)."""
        self.stats.dropped += self.queued
        self.queue.clear()
        self.queued = 0


class LiveServer:
    """Serves channels to Foxglove WebSocket clients from a thread of its own.

    ``host``, ``port`` (0: any free port; :attr:`port` says which), ``backlog``: messages queued
    per client at most. :meth:`advertise` the channels, :meth:`publish` / :meth:`publish_block`
    their messages from any one thread, :meth:`close` at the end.
    """

    def __init__(self, host: str, port: int, backlog: int = 10000, name: str = "amb-cosim"):
        self.name = name
        self.backlog = backlog
        self.channels: list[Advertised] = []
        self.clients: list[_Client] = []
        self.finished: list[ClientStats] = []  # clients that have gone
        self.subscribed = threading.Event()  # set at the first subscription of any client
        self._inbox: collections.deque = collections.deque()
        self._scheduled = False
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._serve, args=(host, port), name="live-view", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join()
            raise self._error

    # -- the server thread -------------------------------------------------------------

    def _serve(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._main(host, port))
        finally:
            self._loop.close()

    async def _main(self, host: str, port: int) -> None:
        from websockets.asyncio.server import serve
        from websockets.typing import Subprotocol

        self._stop = asyncio.Event()
        try:
            server = await serve(
                self._connection,
                host,
                port,
                subprotocols=[Subprotocol(SUBPROTOCOL)],
                compression=None,
                max_size=2**20,
                close_timeout=1,
            )
        except OSError as e:
            self._error = e
            self._ready.set()
            return
        self.port = int(server.sockets[0].getsockname()[1])
        self._ready.set()
        async with server:
            await self._stop.wait()
            server.close()

    async def _connection(self, ws) -> None:
        from websockets.exceptions import ConnectionClosed

        client = _Client(ws, self.backlog)
        self.clients.append(client)
        sender = asyncio.create_task(self._send(client))
        try:
            info = {"op": "serverInfo", "name": self.name, "capabilities": ["time"], "sessionId": str(time.time_ns())}
            await ws.send(json.dumps(info))
            await ws.send(json.dumps({"op": "advertise", "channels": [c.json() for c in self.channels]}))
            async for text in ws:
                if isinstance(text, str):
                    self._request(client, text)
        except ConnectionClosed:
            pass
        finally:
            sender.cancel()
            self.clients.remove(client)
            client.drop_queued()
            self.finished.append(client.stats)

    def _request(self, client: _Client, text: str) -> None:
        """A client's subscribe / unsubscribe (anything else is ignored, as the protocol allows)."""
        try:
            msg = json.loads(text)
        except ValueError:
            return
        op = msg.get("op") if isinstance(msg, dict) else None
        by_id = {c.id: c for c in self.channels}
        if op == "subscribe":
            for s in msg.get("subscriptions", []):
                c = by_id.get(s.get("channelId"))
                if c is not None and isinstance(s.get("id"), int):
                    client.subs[c.id] = s["id"]
                    client.stats.topics.add(c.topic)
                    self.subscribed.set()
        elif op == "unsubscribe":
            gone = set(msg.get("subscriptionIds", []))
            client.subs = {c: s for c, s in client.subs.items() if s not in gone}

    async def _send(self, client: _Client) -> None:
        """Write a client's queue in order, each run of frames at once, a time frame after each;
        waits while the connection holds more than :data:`HIGH_WATER` bytes the client has not
        taken (its queue then fills and drops)."""
        q, transport, st = client.queue, client.ws.transport, client.stats
        while not transport.is_closing():
            if not q:
                client.wake.clear()
                await client.wake.wait()
                continue
            if transport.get_write_buffer_size() > HIGH_WATER:
                await asyncio.sleep(0.002)
                continue
            frames, n, newest = q.popleft()
            client.queued -= n
            transport.write(frames)
            transport.write(time_frame(newest))
            st.sent += n

    def _drain(self) -> None:
        """The inbox into the clients' queues (on the server thread)."""
        self._scheduled = False
        inbox = self._inbox
        while inbox:
            kind, channel, lt, payload = inbox.popleft()
            for client in self.clients:
                if kind == "one":
                    sub = client.subs.get(channel)
                    if sub is not None:
                        body = _DATA_HEADER.pack(MESSAGE_DATA, sub, lt) + payload
                        client.put([(ws_header(len(body)) + body, 1, lt)])
                else:
                    self._put_block(client, lt, payload)

    @staticmethod
    def _put_block(client: _Client, lts: np.ndarray, payloads: list[tuple[int, np.ndarray]]) -> None:
        """A block's frames for one client, point by point (its channels in order within a point),
        built at once and cut into runs of about :data:`RUN_BYTES`."""
        n = len(lts)
        parts = []
        for channel, data in payloads:
            sub = client.subs.get(channel)
            if sub is None:
                continue
            head = np.frombuffer(ws_header(13 + data.shape[1]), np.uint8)
            k = head.size
            frames = np.empty((n, k + 13 + data.shape[1]), np.uint8)
            frames[:, :k] = head
            frames[:, k] = MESSAGE_DATA
            frames[:, k + 1 : k + 5] = np.frombuffer(struct.pack("<I", sub), np.uint8)
            frames[:, k + 5 : k + 13] = lts.astype("<u8").view(np.uint8).reshape(n, 8)
            frames[:, k + 13 :] = data
            parts.append(frames)
        if not parts:
            return
        rows = np.concatenate(parts, axis=1)  # one point's frames per row
        per = max(1, RUN_BYTES // rows.shape[1])
        client.put(
            [
                (rows[r : r + per].tobytes(), min(per, n - r) * len(parts), int(lts[min(r + per, n) - 1]))
                for r in range(0, n, per)
            ]
        )

    # -- the publisher's side ---------------------------------------------------------

    def _hand_over(self, item: tuple) -> None:
        self._inbox.append(item)
        if not self._scheduled:
            self._scheduled = True
            try:
                self._loop.call_soon_threadsafe(self._drain)
            except RuntimeError:  # the server is closed
                pass

    def advertise(self, channels: list[Advertised]) -> None:
        """Make ``channels`` known to every client, connected now or later."""
        self.channels = list(channels)

        def send() -> None:
            msg = json.dumps({"op": "advertise", "channels": [c.json() for c in self.channels]})
            for client in self.clients:
                asyncio.ensure_future(client.ws.send(msg))

        self._loop.call_soon_threadsafe(send)

    def publish(self, channel: int, lt: int, payload: bytes) -> None:
        """One message of ``channel`` at ``lt`` [ns]."""
        self._hand_over(("one", channel, lt, payload))

    def publish_block(self, lts: np.ndarray, payloads: list[tuple[int, np.ndarray]]) -> None:
        """A block of points: their times ``lts`` [ns] and, per channel, (id, points x bytes)."""
        self._hand_over(("block", None, lts, payloads))

    def wait_for_subscriber(self, timeout: float | None, stop: list[str] | None = None) -> bool:
        """Wait until a client subscribes (at most ``timeout`` s; None: no limit, until ``stop`` is
        not empty); then half a second for the rest of its subscriptions. True if one did."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self.subscribed.wait(0.05):
            if stop or (deadline is not None and time.monotonic() >= deadline):
                return False
        time.sleep(0.5)
        return True

    def close(self, linger: float) -> list[ClientStats]:
        """Give the clients up to ``linger`` s to take what is queued for them, then close every
        connection (what a client had not taken by then is counted as dropped; the last messages
        sent may still be on their way, in the network's buffers, when a connection that could
        not say goodbye in a second is cut) and the server; returns every client's
        :class:`ClientStats`."""

        async def finish() -> None:
            self._drain()
            deadline = time.monotonic() + linger
            while any(c.queue or _unsent(c.ws) for c in self.clients) and time.monotonic() < deadline:
                await asyncio.sleep(0.01)
            for c in list(self.clients):
                c.drop_queued()  # what it did not take in time
                try:  # a client still behind cannot take the closing handshake either: cut
                    if _unsent(c.ws):
                        raise TimeoutError
                    await asyncio.wait_for(c.ws.close(), 1.0)
                except TimeoutError:
                    c.stats.cut = True
                    c.ws.transport.abort()
            self._stop.set()

        if self._thread.is_alive():
            done = asyncio.run_coroutine_threadsafe(finish(), self._loop)
            try:
                done.result(timeout=linger + 5)
            except TimeoutError:  # the server thread is a daemon: the process ends without it
                done.cancel()
            self._thread.join(timeout=5)
        return sorted(self.finished + [c.stats for c in self.clients], key=lambda s: s.address)


def _unsent(ws) -> int:
    """Bytes a connection still holds for its client (not yet handed to the operating system)."""
    transport = getattr(ws, "transport", None)
    return transport.get_write_buffer_size() if transport is not None and not transport.is_closing() else 0
