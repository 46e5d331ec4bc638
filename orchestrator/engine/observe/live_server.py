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
without saying how many; the transport is the ``websockets`` package.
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
_TIME_FRAME = struct.Struct("<BQ")
_DATA_HEADER = struct.Struct("<BIQ")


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


class _Client:
    """One connection: its subscriptions (channel id -> subscription id) and its queue of frames."""

    def __init__(self, ws, backlog: int):
        self.ws = ws
        self.subs: dict[int, int] = {}
        self.queue: collections.deque = collections.deque()
        self.in_flight = 0  # 1 while a message is being handed to the connection
        self.backlog = backlog
        self.wake = asyncio.Event()
        peer = getattr(ws, "remote_address", None) or ("?", 0)
        self.stats = ClientStats(address=f"{peer[0]}:{peer[1]}")

    def put(self, frames: list) -> None:
        """Queue data frames, the oldest dropped (and counted) beyond the backlog."""
        q = self.queue
        over = len(q) + len(frames) - self.backlog
        if over > 0:
            self.stats.dropped += over
            if over >= len(q):
                q.clear()
                frames = frames[len(frames) - self.backlog :]
            else:
                for _ in range(over):
                    q.popleft()
        q.extend(frames)
        self.wake.set()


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
            client.stats.dropped += len(client.queue) + client.in_flight
            client.queue.clear()
            client.in_flight = 0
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
        """Send a client's queue in order, a time frame after every stretch; waits on the
        connection when the client reads slowly (its queue then fills and drops)."""
        q, ws, st = client.queue, client.ws, client.stats
        newest = -1
        while True:
            if not q:
                if newest >= 0:
                    await ws.send(_TIME_FRAME.pack(TIME, newest))
                    newest = -1
                client.wake.clear()
                await client.wake.wait()
                continue
            frame = q.popleft()
            client.in_flight = 1
            await ws.send(frame)
            client.in_flight = 0
            st.sent += 1
            newest = max(newest, int.from_bytes(frame[5:13], "little"))
            if not st.sent & 255:
                await ws.send(_TIME_FRAME.pack(TIME, newest))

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
                        client.put([_DATA_HEADER.pack(MESSAGE_DATA, sub, lt) + payload])
                else:
                    self._put_block(client, lt, payload)

    @staticmethod
    def _put_block(client: _Client, lts: np.ndarray, payloads: list[tuple[int, np.ndarray]]) -> None:
        """A block's frames for one client, point by point (its channels in order within a point)."""
        n = len(lts)
        views = []
        for channel, data in payloads:
            sub = client.subs.get(channel)
            if sub is None:
                continue
            frames = np.empty((n, 13 + data.shape[1]), np.uint8)
            frames[:, 0] = MESSAGE_DATA
            frames[:, 1:5] = np.frombuffer(struct.pack("<I", sub), np.uint8)
            frames[:, 5:13] = lts.astype("<u8").view(np.uint8).reshape(n, 8)
            frames[:, 13:] = data
            size = frames.shape[1]
            views.append((memoryview(frames.tobytes()), size))
        if not views:
            return
        keep = range(max(0, n - -(-client.backlog // len(views))), n)  # what can stay queued at most
        client.stats.dropped += (n - len(keep)) * len(views)
        client.put([mv[r * size : (r + 1) * size] for r in keep for mv, size in views])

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
                c.stats.dropped += len(c.queue) + c.in_flight  # what it did not take in time
                c.queue.clear()
                c.in_flight = 0
                try:  # a client still behind cannot take the closing handshake either: cut
                    if _unsent(c.ws):
                        raise TimeoutError
                    await asyncio.wait_for(c.ws.close(), 1.0)
                except TimeoutError:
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
