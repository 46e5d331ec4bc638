"""An MCAP file written chunk by chunk, where a block of points becomes message records at once.

Every record but the messages of a chunk and their message indexes is serialized by the
``mcap`` package's record classes (:mod:`mcap.records`), so the layout follows the MCAP
specification as that package reads and writes it: the magic, a header, then in the data
section the schemas and channels (when registered), metadata and attachments, and the chunks,
each followed by one message index per channel; a ``DataEnd`` with the data section's CRC-32;
the summary (schemas, channels, statistics, chunk, attachment and metadata indexes, summary
offsets), the footer with the summary's CRC-32, the magic.

A chunk holds message records in the order they were added, compressed with zstd (level 1: the
ratio of the default level 3 on recorded doubles, at about twice its speed) in one call, with the
CRC-32 of its uncompressed records. Messages of a block of points are added at once as their
records, built by the caller (:meth:`McapFile.add_block`): their index entries are computed, not
appended one by one.

The stream belongs to one writer thread: the caller's thread counts the messages, computes
their offsets and queues whole chunks (at most :data:`QUEUED` writes ahead, so memory stays
bounded); the writer thread joins, compresses and writes them in order and hands each chunk to
the operating system, so that compression runs beside the simulation on a second core (zstd
and file writes release the GIL). A write error (disk full) is raised as its ``OSError`` by the
caller's next call; nothing is written after it.
"""

from __future__ import annotations

import queue
import struct
import threading
import zlib
from collections import defaultdict
from collections.abc import Callable
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
QUEUED = 2  # writes (chunks, records) waiting for the writer thread at most
LEVEL = 1  # zstd compression level
MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log and publish time
MESSAGE_HEAD_SIZE = MESSAGE_HEAD.size  # 31 bytes before a message's data


def message_dtype(payloads: list[np.dtype]) -> np.dtype:
    """The packed record layout of one point: a message record per channel, each the MCAP message
    header (fields ``op<i>``, ``len<i>``, ``ch<i>``, ``seq<i>``, ``times<i>``: log and publish
    time) followed by its data of layout ``payloads[i]`` (field ``data<i>``)."""
    fields: list[tuple] = []
    for i, payload in enumerate(payloads):
        fields += [(f"op{i}", "u1"), (f"len{i}", "<u8"), (f"ch{i}", "<u2"), (f"seq{i}", "<u4")]
        fields += [(f"times{i}", "<u8", (2,)), (f"data{i}", payload)]
    return np.dtype(fields)


def message_template(dtype: np.dtype, channels: list[int]) -> np.ndarray:
    """One :func:`message_dtype` record with what is the same at every point filled in: the
    opcodes, the record lengths, the channel ids (the rest zero)."""
    record = np.zeros(1, dtype)
    for i, ch in enumerate(channels):
        record[f"op{i}"] = Opcode.MESSAGE
        record[f"len{i}"] = MESSAGE_HEAD_SIZE - 9 + dtype[f"data{i}"].itemsize
        record[f"ch{i}"] = ch
    return record


class McapFile:
    """Writes an MCAP file to the binary stream ``f`` (which it does not close), through a writer
    thread (see the module docstring).

    Times are integer nanoseconds. A chunk is queued by :meth:`write_chunk` only (the caller
    decides when, from :attr:`open_bytes` and its own clocks); :meth:`sync` waits until
    everything queued is handed to the operating system; :meth:`finish` writes the open chunk,
    then the summary, and ends the writer thread; :meth:`abandon` ends it without writing more.
    """

    def __init__(self, f: BinaryIO, library: str):
        self._f = f
        self._crc = 0  # of the data section so far (writer thread)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._attachment_indexes: list[AttachmentIndex] = []  # (writer thread)
        self._metadata_indexes: list[MetadataIndex] = []  # (writer thread)
        self._chunk_indexes: list[ChunkIndex] = []  # (writer thread)
        self._counts: defaultdict[int, int] = defaultdict(int)  # messages per channel
        self._start: int | None = None  # first and last log time of the file
        self._end: int | None = None
        self._pieces: list[bytes | memoryview] = []  # the open chunk's records
        self._size = 0  # their length [B]
        self._index: defaultdict[int, list[np.ndarray]] = defaultdict(list)  # channel -> (log time, offset) rows
        self._singles: defaultdict[int, list[int]] = defaultdict(
            list
        )  # channel -> log time, offset, ... not in _index yet
        self._chunk_start: int | None = None
        self._chunk_end = 0
        self._jobs: queue.Queue[Callable[[], object] | None] = queue.Queue(maxsize=QUEUED)
        self._error: Exception | None = None  # the writer thread's, raised by the next call
        self._thread = threading.Thread(target=self._work, name="mcap-writer", daemon=True)
        self._thread.start()
        self._staged: list[Callable[[], object]] = []  # small writes, queued with the next write
        self._stage(lambda: self._write(MAGIC))
        self._stage(lambda: self._records(Header(profile="", library=library)))

    # -- what the data section holds outside chunks ------------------------------------------
    def schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema (written with the next write queued); returns its id (1, 2, ...)."""
        s = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(s)
        self._stage(lambda: self._records(s))
        return s.id

    def channel(self, topic: str, encoding: str, schema_id: int, metadata: dict[str, str] | None = None) -> int:
        """Register a channel (written with the next write queued); returns its id (1, 2, ...)."""
        c = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=encoding,
            schema_id=schema_id,
            metadata=metadata or {},
        )
        self._channels.append(c)
        self._stage(lambda: self._records(c))
        return c.id

    def metadata(self, name: str, data: dict[str, str]) -> None:
        m = Metadata(name=name, metadata=data)
        self._stage(lambda: self._metadata(m))

    def attachment(self, name: str, media_type: str, data: bytes, create_time: int, log_time: int) -> None:
        a = Attachment(create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data)
        self._stage(lambda: self._attachment(a))

    def _metadata(self, m: Metadata) -> None:
        offset = self._f.tell()
        length = self._records(m)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=m.name))

    def _attachment(self, a: Attachment) -> None:
        offset = self._f.tell()
        length = self._records(a)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                log_time=a.log_time,
                create_time=a.create_time,
                data_size=len(a.data),
                name=a.name,
                media_type=a.media_type,
            )
        )

    # -- messages into the open chunk --------------------------------------------------------
    @property
    def open_bytes(self) -> int:
        """Uncompressed bytes of the chunk being filled."""
        return self._size

    def add_message(self, channel: int, log_time: int, data: bytes, sequence: int) -> None:
        """One message (publish time = log time)."""
        self._singles[channel] += (log_time, self._size)
        head = MESSAGE_HEAD.pack(
            Opcode.MESSAGE, MESSAGE_HEAD_SIZE - 9 + len(data), channel, sequence, log_time, log_time
        )
        self._pieces += (head, data)
        self._size += MESSAGE_HEAD_SIZE + len(data)
        self._counted(channel, 1, log_time, log_time)

    def add_block(
        self, records: bytes | memoryview, dtype: np.dtype, channels: list[int], log_times: np.ndarray
    ) -> None:
        """Points of :func:`message_dtype` records, complete (``records``: their bytes, points x
        ``dtype.itemsize``), one message per channel each, logged at ``log_times`` [ns] (one per
        point, ascending): their index entries computed here, the records kept as they are."""
        n = len(log_times)
        if not n:
            return
        assert dtype.fields is not None
        entries = np.empty((len(channels), n, 2), np.uint64)  # per channel: (log time, offset) rows
        entries[:, :, 0] = log_times
        entries[:, :, 1] = np.arange(0, n * dtype.itemsize, dtype.itemsize, dtype=np.uint64)
        starts = [self._size + dtype.fields[f"op{i}"][1] for i in range(len(channels))]
        entries[:, :, 1] += np.array(starts, np.uint64)[:, None]
        first, last = int(log_times[0]), int(log_times[-1])
        for ch, rows in zip(channels, entries):
            self._flush_singles(ch)  # (the entries stay in the order of the messages)
            self._index[ch].append(rows)
            self._counted(ch, n, first, last)
        self._pieces.append(records)
        self._size += n * dtype.itemsize

    def _flush_singles(self, channel: int) -> None:
        if singles := self._singles.pop(channel, None):
            self._index[channel].append(np.array(singles, np.uint64).reshape(-1, 2))

    def _counted(self, channel: int, n: int, first: int, last: int) -> None:
        self._counts[channel] += n
        self._chunk_start = first if self._chunk_start is None else min(self._chunk_start, first)
        self._chunk_end = max(self._chunk_end, last)

    # -- chunks ------------------------------------------------------------------------------
    def write_chunk(self) -> None:
        """Queue the open chunk (none if it is empty) for writing; a new one is opened."""
        if not self._size:
            return
        assert self._chunk_start is not None
        pieces = self._pieces
        for ch in list(self._singles):
            self._flush_singles(ch)
        start, end = self._chunk_start, self._chunk_end
        index = {ch: np.concatenate(parts) for ch, parts in self._index.items()}
        self._start = start if self._start is None else min(self._start, start)
        self._end = end if self._end is None else max(self._end, end)
        self._pieces, self._size, self._index = [], 0, defaultdict(list)
        self._chunk_start, self._chunk_end = None, 0
        self._put(lambda: self._chunk(pieces, start, end, index))

    def _chunk(self, pieces: list[bytes | memoryview], start: int, end: int, index: dict[int, np.ndarray]) -> None:
        """Write a chunk of the records ``pieces`` (messages from ``start`` to ``end`` [ns]) and its
        message indexes ({channel: rows of (log time, offset)}); hand the file to the OS."""
        data = b"".join(pieces)
        chunk = Chunk(
            compression="zstd",
            data=zstandard.ZstdCompressor(level=LEVEL).compress(data),
            message_start_time=start,
            message_end_time=end,
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        at = self._f.tell()
        length = self._records(chunk)
        offsets: dict[int, int] = {}
        indexes: list[bytes] = []
        pos = at + length
        for ch, entries in index.items():
            # a record of opcode, length, channel, the entries' byte length, then the entries
            head = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + entries.nbytes, ch, entries.nbytes)
            offsets[ch] = pos
            indexes += (head, entries.astype("<u8").tobytes())
            pos += len(head) + entries.nbytes
        self._write(b"".join(indexes))
        self._f.flush()
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=at,
                chunk_length=length,
                message_index_offsets=offsets,
                message_index_length=pos - at - length,
                compression=chunk.compression,
                compressed_size=len(chunk.data),
                uncompressed_size=chunk.uncompressed_size,
            )
        )

    # -- the end -----------------------------------------------------------------------------
    def sync(self) -> None:
        """Wait until everything queued is written and handed to the operating system."""
        self._put(self._f.flush)
        self._jobs.join()
        self._raise()

    def finish(self) -> None:
        """Write the open chunk, the data end, the summary and the footer; end the writer thread
        (also when an earlier write failed: then its error is raised)."""
        try:
            self.write_chunk()
            self._put(self._summary)
        finally:
            self._end_thread()
        self._raise()

    def abandon(self) -> None:
        """End the writer thread without writing more (after a write error)."""
        if self._error is None:
            self._error = OSError("the recording was abandoned")
        self._end_thread()

    def _end_thread(self) -> None:
        if self._thread.is_alive():
            self._jobs.put(None)
            self._thread.join()

    def _summary(self) -> None:
        """The data end, the summary section, the footer and the closing magic."""
        self._records(DataEnd(data_section_crc=self._crc))
        summary_start = self._f.tell()
        b = RecordBuilder()
        offsets = []
        groups: list[tuple[int, list]] = [
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (
                Opcode.STATISTICS,
                [
                    Statistics(
                        message_count=sum(self._counts.values()),
                        schema_count=len(self._schemas),
                        channel_count=len(self._channels),
                        attachment_count=len(self._attachment_indexes),
                        metadata_count=len(self._metadata_indexes),
                        chunk_count=len(self._chunk_indexes),
                        message_start_time=self._start or 0,
                        message_end_time=self._end or 0,
                        channel_message_counts=dict(self._counts),
                    )
                ],
            ),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ]
        for opcode, records in groups:
            at = b.count
            for r in records:
                r.write(b)
            offsets.append(
                SummaryOffset(group_opcode=opcode, group_start=summary_start + at, group_length=b.count - at)
            )
        offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), zlib.crc32(summary))
        self._f.write(summary)
        Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc).write(b)
        self._f.write(b.end() + MAGIC)
        self._f.flush()

    # -- the writer thread -------------------------------------------------------------------
    def _stage(self, job: Callable[[], object]) -> None:
        """A small write (a schema, channel, metadata, attachment record): queued with the next
        write, so that registering a run's records costs one hand-over, not one each."""
        self._raise()
        self._staged.append(job)

    def _put(self, job: Callable[[], object]) -> None:
        self._raise()
        if self._staged:
            staged, self._staged = self._staged, []
            self._jobs.put(lambda: [j() for j in staged])
        self._jobs.put(job)

    def _raise(self) -> None:
        if self._error is not None:
            raise self._error

    def _work(self) -> None:
        """The writer thread: run the queued writes in order until ``None``; after an error (a
        write's ``OSError``, or any other, raised as it is in the caller's thread) the rest is
        dropped, so the thread never ends before it is told to and never blocks a caller."""
        while (job := self._jobs.get()) is not None:
            try:
                if self._error is None:
                    job()
            except Exception as e:
                self._error = e
            finally:
                self._jobs.task_done()
        self._jobs.task_done()

    def _records(self, *records) -> int:
        """Write records into the data section; returns their length [B]."""
        b = RecordBuilder()
        for r in records:
            r.write(b)
        data = b.end()
        self._write(data)
        return len(data)

    def _write(self, data: bytes) -> None:
        self._crc = zlib.crc32(data, self._crc)
        self._f.write(data)
