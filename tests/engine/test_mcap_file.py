"""The MCAP writer of the recorder (orchestrator/engine/observe/mcap_file.py), read back by the
``mcap`` package: single messages and numpy-built blocks in one file, every record's CRC, the
statistics and indexes of the summary, and every message index entry pointing at its message."""

import io
import struct
import zlib

import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, MessageIndex
from mcap.stream_reader import StreamReader

from amb_cosim.orchestrator.engine.observe.mcap_file import McapFile, message_dtype, message_template


def write_sample(f) -> list[tuple[int, int, int, bytes]]:
    """A file of two channels of fixed-size messages in blocks, single messages on a third
    channel between them, three chunks; returns the messages (channel, log time, sequence, data)
    in the order written."""
    w = McapFile(f, library="test")
    s = w.schema("a", "ros2msg", b"float64 x\n")
    a, b = w.channel("/a", "cdr", s), w.channel("/b", "cdr", s, {"k": "v"})
    ev = w.channel("/events", "json", w.schema("log", "jsonschema", b"{}"))
    w.metadata("run", {"x": "1"})
    w.attachment("run.toml", "application/toml", b"stop_time = 1\n", create_time=5, log_time=0)
    rng = np.random.default_rng(1)
    sent = []
    seq = 0
    dtype = message_dtype([np.dtype((np.uint8, (12,))), np.dtype((np.uint8, (20,)))])
    for block, n in enumerate((7, 1, 300, 40)):
        w.add_message(ev, 1000 * block, f'{{"n": {block}}}'.encode(), 0)
        sent.append((ev, 1000 * block, 0, f'{{"n": {block}}}'.encode()))
        times = np.arange(n, dtype=np.uint64) + 1000 * block
        payload = [rng.integers(0, 256, (n, 12), dtype=np.uint8), rng.integers(0, 256, (n, 20), dtype=np.uint8)]

        rec = np.repeat(message_template(dtype, [a, b]), n)
        for i in (0, 1):
            rec[f"times{i}"] = times[:, None]
            rec[f"data{i}"] = payload[i]
            rec[f"seq{i}"] = np.arange(seq, seq + n)
        w.add_block(rec.tobytes(), dtype, [a, b], times)
        for r in range(n):
            sent += [
                (a, int(times[r]), seq + r, payload[0][r].tobytes()),
                (b, int(times[r]), seq + r, payload[1][r].tobytes()),
            ]
        seq += n
        if block != 1:
            w.write_chunk()
    w.finish()
    return sent


def test_the_mcap_reader_reads_back_every_message_and_the_summary():
    f = io.BytesIO()
    sent = write_sample(f)
    f.seek(0)
    r = make_reader(f, validate_crcs=True)
    got = [(c.id, m.log_time, m.sequence, m.data) for _, c, m in r.iter_messages(log_time_order=False)]
    assert got == sent
    assert all(m.publish_time == m.log_time for _, _, m in make_reader(io.BytesIO(f.getvalue())).iter_messages())
    summary = r.get_summary()
    st = summary.statistics
    assert st.message_count == len(sent) and st.chunk_count == 3 and st.channel_count == 3 and st.schema_count == 2
    assert st.channel_message_counts == {1: 348, 2: 348, 3: 4}
    assert (st.message_start_time, st.message_end_time) == (0, 3039)
    assert st.attachment_count == 1 and st.metadata_count == 1
    assert summary.channels[2].metadata == {"k": "v"} and summary.channels[3].topic == "/events"
    (att,) = r.iter_attachments()
    assert (att.name, att.data, att.create_time) == ("run.toml", b"stop_time = 1\n", 5)
    assert [(m.name, m.metadata) for m in r.iter_metadata()] == [("run", {"x": "1"})]
    # time-ordered reading goes through the chunk indexes
    ordered = [m.log_time for _, _, m in r.iter_messages(log_time_order=True)]
    assert ordered == sorted(ordered) and len(ordered) == len(sent)


def test_every_message_index_entry_points_at_its_message_and_the_data_crc_holds():
    f = io.BytesIO()
    write_sample(f)
    raw = f.getvalue()
    chunk, entries, data_end = None, 0, None
    for record in StreamReader(io.BytesIO(raw), skip_magic=False, emit_chunks=True).records:
        if isinstance(record, Chunk):
            chunk = zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size)
            assert zlib.crc32(chunk) == record.uncompressed_crc and len(chunk) == record.uncompressed_size
        elif isinstance(record, MessageIndex):
            assert chunk is not None
            for log_time, offset in record.records:
                op, _, channel, _, t = struct.unpack_from("<BQHIQ", chunk, offset)
                assert (op, channel, t) == (0x05, record.channel_id, log_time)
                entries += 1
        elif isinstance(record, DataEnd):
            data_end = record
    assert entries == 348 * 2 + 4
    (summary_start,) = struct.unpack_from("<Q", raw, len(raw) - 8 - 29 + 9)  # the footer's first field
    data_end_at = summary_start - 13  # DataEnd: opcode, length, CRC
    assert raw[data_end_at] == 0x0F
    assert data_end is not None and data_end.data_section_crc == zlib.crc32(raw[:data_end_at])


@pytest.mark.parametrize("size, seconds", [(64 * 1024, 1.0), (1024 * 1024, 0.005)], ids=["by-size", "by-time"])
def test_the_compiled_loop_recording_keeps_the_chunk_rules(tmp_path, fmu_cache, size, seconds):
    """The hammer in the compiled loop (native FMUs), 0.05 s, recorded with chunks bounded by
    size (64 KiB) or by simulated time (5 ms): blocks of points are split inside so that no
    chunk passes the bound, and the chunks hold every point once, in order."""
    from amb_cosim import models
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.config.runfile import read_run
    from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
    from amb_cosim.orchestrator.engine.run import load

    cfg = read_run(models.SHIPPED / "hammer.toml")
    cfg.stop_time = 0.05
    ext = amb_extensions(native=True)
    sim = load(cfg, extensions=ext)
    out = tmp_path / "h.mcap"
    try:
        res = sim.run([McapRecorder(out, chunk_size=size, chunk_seconds=seconds), *ext.observers()])
    finally:
        sim.system.close()
    assert res.status == "ok" and sim.loop == "compiled"
    with open(out, "rb") as f:
        r = make_reader(f, validate_crcs=True)
        chunks = r.get_summary().chunk_indexes
        per_point = sum(39 + 8 * (1 + len(ch.names)) for ch in sim.log_channels)  # header 31 + CDR 4 + doubles
        total = sum(c.uncompressed_size for c in chunks)
        assert len(chunks) >= min(total / size, cfg.stop_time / seconds), len(chunks)
        for c in chunks:
            assert c.uncompressed_size < size + per_point + 4096, c  # (+ the events of a chunk)
            assert c.message_end_time - c.message_start_time < seconds * 1e9, c
        rotor = [m.log_time for _, ch, m in r.iter_messages(topics=["/rotor"], log_time_order=False)]
    assert rotor == [round(k * cfg.step * 1e9) for k in range(res.steps + 1)]


class FullDisk(io.BytesIO):
    """A stream that takes ``limit`` bytes, then fails as a full disk does."""

    def __init__(self, limit: int):
        super().__init__()
        self.limit = limit

    def write(self, b) -> int:
        if self.tell() + len(b) > self.limit:
            raise OSError(28, "No space left on device")
        return super().write(b)


def test_a_write_error_of_the_writer_thread_reaches_the_caller_and_nothing_hangs():
    w = McapFile(FullDisk(20_000), library="test")
    ch = w.channel("/a", "cdr", w.schema("a", "ros2msg", b"float64 x\n"))
    payload = np.random.default_rng(2).integers(0, 256, 2048, dtype=np.uint8).tobytes()  # (incompressible)
    with pytest.raises(OSError) as e:
        for k in range(1000):  # chunks of 20 messages: the limit is passed after a few
            w.add_message(ch, k, payload, k)
            if k % 20 == 19:
                w.write_chunk()
    assert e.value.errno == 28  # (raised by a later call: the writer thread met it)
    with pytest.raises(OSError):
        w.finish()  # the error stays; the writer thread has ended
    assert not w._thread.is_alive()
