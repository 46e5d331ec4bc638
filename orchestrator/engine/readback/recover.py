"""``amb-cosim recover``: salvage an unfinished MCAP file (a killed run, a full disk).

The recorder writes the header, metadata and attachments first and the messages in chunks; a
killed process leaves every chunk written so far complete on disk, and no summary section.
:func:`recover` streams the file record by record (mcap's StreamReader, chunk CRCs checked),
writes every schema, channel, message, metadata record and attachment into a new, indexed file
as it reads them, stops at the first incomplete or corrupt record, and adds a ``recovered``
metadata record saying how much was salvaged. Memory holds one chunk at a time, whatever the
size of the file.
"""

from __future__ import annotations

from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from ..errors import UserError


class _Copy:
    """Copies the records of an MCAP stream into ``w`` (ids renumbered), counting what it kept."""

    def __init__(self, w: Writer):
        self.w = w
        self.schemas: dict[int, int] = {}  # id in the broken file -> id in the new one
        self.channels: dict[int, int] = {}
        self.messages = self.attachments = self.records = 0
        self.end = 0  # [ns] the latest log time kept

    def keep(self, r) -> None:
        w = self.w
        if isinstance(r, Schema):  # (a finished file repeats them in its summary)
            if r.id not in self.schemas:
                self.schemas[r.id] = w.register_schema(r.name, r.encoding, r.data)
        elif isinstance(r, Channel):
            if r.id in self.channels:
                return
            sid = self.schemas.get(r.schema_id, 0)
            self.channels[r.id] = w.register_channel(r.topic, r.message_encoding, sid, dict(r.metadata))
        elif isinstance(r, Message):
            if r.channel_id in self.channels:
                w.add_message(self.channels[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
                self.messages += 1
                self.end = max(self.end, r.log_time)
        elif isinstance(r, Metadata):
            w.add_metadata(r.name, dict(r.metadata))
        elif isinstance(r, Attachment):
            w.add_attachment(r.create_time, r.log_time, r.name, r.media_type, r.data)
            self.attachments += 1
        else:
            return
        self.records += 1


def recover(broken: Path | str, fixed: Path | str) -> dict:
    """Write the salvageable content of ``broken`` to ``fixed``; returns what was kept."""
    broken, fixed = Path(broken), Path(fixed)
    if not broken.is_file():
        raise UserError(f"MCAP file not found: {broken}")
    if fixed.resolve() == broken.resolve():
        raise UserError("recover writes a new file: give another -o than the broken file")
    if not fixed.name or fixed.is_dir():
        raise UserError(f"recover -o {str(fixed)!r}: give the name of the file to write")
    tmp = fixed.with_name(fixed.name + ".part")
    stopped = ""  # why reading stopped before the end ("": it did not)
    try:
        with open(broken, "rb") as f, open(tmp, "wb") as out:
            w = Writer(out)
            w.start(profile="", library="amb-cosim recover")
            got = _Copy(w)
            try:
                for r in StreamReader(f, validate_crcs=True).records:
                    got.keep(r)
            except Exception as e:  # the truncated or corrupt tail: everything before it is kept
                stopped = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            if not got.records:
                raise UserError(
                    f"{broken}: nothing recoverable (not an MCAP file, or cut before the recording "
                    f"started{': ' + stopped if stopped else ''})"
                )
            w.add_metadata(
                "recovered",
                {
                    "from": str(broken),
                    "messages": str(got.messages),
                    "stopped_at": stopped or "end of file (nothing was missing)",
                },
            )
            w.finish()
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(fixed)
    return {
        "file": fixed,
        "messages": got.messages,
        "channels": len(got.channels),
        "attachments": got.attachments,
        "stopped_at": stopped,
        "end": got.end / 1e9,
    }
