"""``amb-cosim recover``: salvage an unfinished MCAP file (a killed run, a full disk).

The recorder writes messages in chunks; a killed process leaves every chunk written so far
complete on disk, and no summary section. :func:`recover` streams the file record by record
(mcap's StreamReader), stops at the first incomplete or corrupt record, and writes every schema,
channel, message, metadata record and attachment read so far into a new, indexed file, plus a
``recovered`` metadata record saying how much was salvaged.
"""

from __future__ import annotations

from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from ..errors import UserError


class _Salvaged:
    """The records read from an MCAP file up to its first incomplete or corrupt one."""

    def __init__(self, path: Path):
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.messages: list[Message] = []
        self.metadata: list[Metadata] = []
        self.attachments: list[Attachment] = []
        self.stopped = ""  # why reading stopped before the end ("": it did not)
        with open(path, "rb") as f:
            try:
                for r in StreamReader(f, validate_crcs=True).records:
                    self._keep(r)
            except Exception as e:  # the truncated or corrupt tail: everything before it is kept
                self.stopped = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__

    def _keep(self, r) -> None:
        if isinstance(r, Schema):
            self.schemas[r.id] = r
        elif isinstance(r, Channel):
            self.channels[r.id] = r
        elif isinstance(r, Message):
            self.messages.append(r)
        elif isinstance(r, Metadata):
            self.metadata.append(r)
        elif isinstance(r, Attachment):
            self.attachments.append(r)


def recover(broken: Path | str, fixed: Path | str) -> dict:
    """Write the salvageable content of ``broken`` to ``fixed``; returns what was kept."""
    broken, fixed = Path(broken), Path(fixed)
    if not broken.is_file():
        raise UserError(f"MCAP file not found: {broken}")
    if fixed.resolve() == broken.resolve():
        raise UserError("recover writes a new file: give another -o than the broken file")
    got = _Salvaged(broken)
    schemas, channels, messages = got.schemas, got.channels, got.messages
    metadata, attachments, stopped = got.metadata, got.attachments, got.stopped
    if not channels and not messages:
        raise UserError(
            f"{broken}: nothing recoverable (not an MCAP file, or cut before its first chunk"
            f"{': ' + stopped if stopped else ''})"
        )
    tmp = fixed.with_name(fixed.name + ".part")
    with open(tmp, "wb") as out:
        w = Writer(out)
        w.start(profile="", library="amb-cosim recover")
        sid = {i: w.register_schema(s.name, s.encoding, s.data) for i, s in schemas.items()}
        cid = {
            i: w.register_channel(c.topic, c.message_encoding, sid.get(c.schema_id, 0), dict(c.metadata))
            for i, c in channels.items()
        }
        kept = 0
        for m in sorted(messages, key=lambda m: m.log_time):  # chunks are in order; be sure
            if m.channel_id in cid:
                w.add_message(cid[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
                kept += 1
        for md in metadata:
            w.add_metadata(md.name, dict(md.metadata))
        for a in attachments:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        w.add_metadata(
            "recovered",
            {"from": str(broken), "messages": str(kept), "stopped_at": stopped or "end of file (nothing was missing)"},
        )
        w.finish()
    tmp.replace(fixed)
    return {
        "file": fixed,
        "messages": kept,
        "channels": len(cid),
        "attachments": len(attachments),
        "stopped_at": stopped,
        "end": max((m.log_time for m in messages), default=0) / 1e9,
    }
