"""Read an MCAP file written by a run back: channels, signals, duration, the run summary.

Both encodings of :mod:`.mcap_log`: a ``cdr`` channel's messages are joined and read as one
numpy record array (the payload after the 4-byte header, ``1 + n`` 8-byte fields per message:
float64, or the int64 / uint64 its ``types`` metadata names) and named by the channel's
``fields`` metadata; a ``json`` channel is decoded message by message.

Where every signal channel read is ``cdr`` and the file is chunked (ours always are), the
messages are not decoded one by one through the mcap reader (some 10 us each): each chunk listed
in the summary's chunk index is read, decompressed and CRC-checked, its records are walked by
their (opcode, length) framing -- the MCAP specification's record layout -- and each channel's
payloads are gathered with one numpy index per chunk (:func:`_cdr_by_chunk`). The mcap library
still reads the file's structure (summary, channels, chunk index).
"""

from __future__ import annotations

import io
import json
import struct
import zlib
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk

from ..errors import UserError
from ..observe.mcap_log import CDR_HEADER, FIELD_TYPES

MAGIC = b"\x89MCAP0\r\n"


def _reader(f, path: Path):
    """A reader of a finished MCAP file; an unfinished one is one line pointing to ``recover``."""
    try:
        r = make_reader(f, validate_crcs=True)
        summary = r.get_summary()
    except Exception as e:
        f.seek(0)
        if f.read(len(MAGIC)) != MAGIC:
            raise UserError(f"{path}: not an MCAP file ({type(e).__name__})") from None
        summary = None  # an MCAP start without a valid end: the writer never finished
    if summary is None:
        raise UserError(
            f"{path}: unfinished MCAP file (no summary section: the run was killed or the disk "
            f"filled up); `amb-cosim recover {path} -o fixed.mcap` salvages every complete chunk"
        )
    return r


def _damaged(path: Path, e: Exception) -> UserError:
    return UserError(
        f"{path}: damaged MCAP file ({type(e).__name__}: {e}); "
        f"`amb-cosim recover {path} -o fixed.mcap` salvages the intact part"
    )


def _messages(path: Path, topics: list[str] | None, ordered: bool = True):
    """(channel, message payload: decoded JSON, or the bytes of a cdr message) of ``topics``
    (all if None), in log-time order (``ordered``) or in file order (twice as fast)."""
    with open(path, "rb") as f:
        try:
            for _, channel, message in _reader(f, path).iter_messages(topics=topics, log_time_order=ordered):
                enc = channel.message_encoding
                yield channel, (json.loads(message.data) if enc == "json" else message.data if enc == "cdr" else None)
        except UserError:
            raise
        except Exception as e:
            raise _damaged(path, e) from None


def _cdr_fields(channel) -> list[str]:
    """The variable names of a cdr channel, in field order ("t" first)."""
    fields = json.loads(channel.metadata.get("fields", "null"))
    if not isinstance(fields, list) or not fields or not all(isinstance(n, str) for n in fields):
        raise ValueError(f"channel {channel.topic}: no 'fields' metadata naming its doubles")
    return fields


DTYPES = {t: dtype for t, (_, dtype) in FIELD_TYPES.items()}


def _cdr_dtype(channel) -> np.dtype:
    """The numpy record of one message of a cdr channel (after the 4-byte header): its fields,
    float64 each unless the ``types`` metadata says int64 or uint64."""
    fields = _cdr_fields(channel)
    types = json.loads(channel.metadata.get("types", "null")) or ["float64"] * len(fields)
    if len(types) != len(fields) or not all(t in DTYPES for t in types):
        raise ValueError(f"channel {channel.topic}: its 'types' metadata does not match its fields")
    return np.dtype([(f"f{i}", DTYPES[t]) for i, t in enumerate(types)])


def _columns(channel, records: np.ndarray) -> dict[str, np.ndarray]:
    """{field: array} of a channel's records (:func:`_cdr_dtype`)."""
    return {n: records[f"f{i}"].copy() for i, n in enumerate(_cdr_fields(channel))}


def _cdr_arrays(channel, payloads: list[bytes]) -> dict[str, np.ndarray]:
    """{field: array} of a cdr channel's messages (each 4 + 8 n bytes)."""
    dt = _cdr_dtype(channel)
    size = 4 + dt.itemsize
    if any(len(p) != size or p[:4] != CDR_HEADER for p in payloads):
        raise ValueError(f"channel {channel.topic}: a message is not {size} bytes of little-endian CDR")
    return _columns(channel, np.frombuffer(b"".join(p[4:] for p in payloads), dt))


_FRAME = struct.Struct("<BQ")  # record opcode, content length
_CHANNEL_ID = struct.Struct("<H")
MESSAGE = 0x05  # the opcode of a Message record
MESSAGE_HEAD = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


def _chunk_data(raw: bytes) -> bytes:
    """The uncompressed records of one Chunk record (``raw``: opcode, length, content), CRC-checked."""
    chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[9:])))
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"chunk compression {chunk.compression!r} (ours write zstd)")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    return data


def _message_starts(data: bytes, channels: dict, size: dict[int, int]) -> dict[int, list[int]]:
    """{channel id: offsets of its messages' CDR payloads} in one chunk's records ``data``."""
    starts: dict[int, list[int]] = {cid: [] for cid in channels}
    pos, end = 0, len(data)
    frame, chan = _FRAME.unpack_from, _CHANNEL_ID.unpack_from
    while pos < end:
        op, n = frame(data, pos)
        if op == MESSAGE:
            cid = chan(data, pos + 9)[0]
            st = starts.get(cid)
            if st is not None:
                if n != MESSAGE_HEAD + size[cid]:
                    raise ValueError(f"channel {channels[cid].topic}: a message is not {size[cid]} bytes of CDR")
                st.append(pos + 9 + MESSAGE_HEAD)
        pos += 9 + n
    if pos != end:
        raise ValueError("a chunk's records overrun it")
    return starts


def _cdr_by_chunk(f, summary, channels: dict) -> dict[str, dict[str, np.ndarray]]:
    """{topic: {field: array}} of the cdr ``channels`` (id -> channel), chunk by chunk in file order."""
    dtypes = {cid: _cdr_dtype(ch) for cid, ch in channels.items()}
    size = {cid: 4 + dt.itemsize for cid, dt in dtypes.items()}
    parts: dict[int, list[np.ndarray]] = {cid: [] for cid in channels}
    header = np.frombuffer(CDR_HEADER, np.uint8)
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        if not any(cid in channels for cid in ci.message_index_offsets):
            continue
        f.seek(ci.chunk_start_offset)
        data = _chunk_data(f.read(ci.chunk_length))
        buf = np.frombuffer(data, np.uint8)
        for cid, st in _message_starts(data, channels, size).items():
            if st:
                rows = buf[np.asarray(st)[:, None] + np.arange(size[cid])]
                if np.any(rows[:, :4] != header):
                    raise ValueError(f"channel {channels[cid].topic}: a message is not little-endian CDR")
                parts[cid].append(rows[:, 4:].copy().view(dtypes[cid]).ravel())
    out = {}
    for cid, ch in channels.items():
        if parts[cid]:  # (a channel without messages is absent, as in the message path)
            out[ch.topic] = _columns(ch, np.concatenate(parts[cid]))
    return out


def _read_by_chunk(path: Path, topics: list[str] | None) -> dict[str, dict[str, np.ndarray]] | None:
    """The signals through :func:`_cdr_by_chunk`, or None where it does not apply (a json channel,
    an unchunked file)."""
    with open(path, "rb") as f:
        summary = _reader(f, path).get_summary()
        chans = {
            cid: ch
            for cid, ch in summary.channels.items()
            if ch.topic != "/events" and (topics is None or ch.topic in topics)
        }
        if not summary.chunk_indexes or any(ch.message_encoding != "cdr" for ch in chans.values()):
            return None
        try:
            return _cdr_by_chunk(f, summary, chans)
        except Exception as e:  # any record that does not parse: a damaged file, one line
            raise _damaged(path, e) from None


def read_signals(path: Path | str, topics: list[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """{topic: {field: array}} of every signal channel except /events ("t" included), or of ``topics``."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"MCAP file not found: {path}")
    out = _read_by_chunk(path, topics)
    if out is not None:
        return _time_ordered(out)
    data: dict[str, dict[str, list]] = {}
    exact: dict[str, dict[str, str]] = {}  # json channels: {field: int64 | uint64}
    cdr: dict[str, tuple] = {}
    for channel, msg in _messages(path, topics, ordered=False):
        if channel.topic == "/events":
            continue
        if isinstance(msg, bytes):
            cdr.setdefault(channel.topic, (channel, []))[1].append(msg)
        elif isinstance(msg, dict):
            if channel.topic not in data:
                exact[channel.topic] = json.loads(channel.metadata.get("types", "{}"))
            d = data.setdefault(channel.topic, {})
            for k, v in msg.items():
                d.setdefault(k, []).append(v)
    try:
        out = {t: {k: np.asarray(v, DTYPES[exact[t].get(k, "float64")]) for k, v in d.items()} for t, d in data.items()}
    except (TypeError, ValueError) as e:
        raise UserError(f"{path}: a channel holds values that are not numbers ({e})") from None
    try:
        out.update({t: _cdr_arrays(channel, payloads) for t, (channel, payloads) in cdr.items()})
    except ValueError as e:
        raise _damaged(path, e) from None
    return _time_ordered(out)


def _time_ordered(out: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
    for sig in out.values():  # read in file order: our files are in time order, others may not be
        t = sig.get("t")
        if t is not None and np.any(np.diff(t) < 0):
            order = np.argsort(t, kind="stable")
            for k in sig:
                sig[k] = sig[k][order]
    return out


def read_events(path: Path | str) -> list[dict]:
    path = Path(path)
    if not path.is_file():
        raise UserError(f"MCAP file not found: {path}")
    return [m for _, m in _messages(path, ["/events"]) if isinstance(m, dict)]


def info(path: Path | str) -> dict:
    """Channels, signals, duration, metadata and the summary recomputed from the messages."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"MCAP file not found: {path}")
    try:
        return _info(path)
    except (KeyError, ValueError, TypeError, AttributeError) as e:  # records that parse but make no sense
        raise UserError(
            f"{path}: damaged MCAP file ({type(e).__name__}: {e}); "
            f"`amb-cosim recover {path} -o fixed.mcap` salvages the intact part"
        ) from None


def _channel_info(summary, stats) -> dict[str, dict]:
    """{topic: messages, schema, encoding and {signal: description [unit]}} of a file's channels."""
    channels = {}
    for cid, ch in summary.channels.items():
        schema = summary.schemas.get(ch.schema_id)
        if ch.message_encoding == "cdr":
            desc, units = (json.loads(ch.metadata.get(k, "{}")) for k in ("descriptions", "units"))
            signals = {
                n: "simulation time [s]" if n == "t" else f"{desc.get(n, '')} [{units.get(n) or '1'}]".strip()
                for n in _cdr_fields(ch)
            }
        else:
            props = json.loads(schema.data).get("properties", {}) if schema else {}
            signals = {k: v.get("description", "") for k, v in props.items()}
        channels[ch.topic] = {
            "messages": stats.channel_message_counts.get(cid, 0) if stats else None,
            "schema": schema.name if schema else "",
            "encoding": ch.message_encoding,
            "signals": signals,
        }
    return channels


def _info(path: Path) -> dict:
    with open(path, "rb") as f:
        r = _reader(f, path)
        summary = r.get_summary()
        try:
            meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
            attachments = [a.name for a in r.iter_attachments()]
        except Exception as e:
            raise _damaged(path, e) from None
        stats = summary.statistics
        channels = _channel_info(summary, stats)
    run = meta.get("run", {})
    step = float(run.get("step", "nan"))
    s = meta.get("summary", {})
    t0 = stats.message_start_time / 1e9 if stats else 0.0
    t1 = stats.message_end_time / 1e9 if stats else 0.0
    return {
        "file": str(path),
        "channels": channels,
        "attachments": attachments,
        "metadata": meta,
        "duration": t1 - t0,
        "start": t0,
        "end": t1,
        "status": s.get("status", "recovered" if "recovered" in meta else "unknown"),
        "message": s.get("message", ""),
        # a recovered file has no summary: the points it holds, from its first to its last message
        "steps": int(s["steps"]) if "steps" in s else (round((t1 - t0) / step) if step > 0 else 0),
        "step": step,
        "sim_time": float(s.get("sim_time", t1 - t0)),
        "wall_time": float(s["wall_time"]) if "wall_time" in s else None,
        "real_time_factor": float(s.get("real_time_factor", "nan")),
        "events": [str(e["message"]) for e in read_events(path)],
    }
