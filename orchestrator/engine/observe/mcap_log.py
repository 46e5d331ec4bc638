"""MCAP recording of a run, readable by Foxglove and PlotJuggler without configuration.

* one channel per instance, topic ``/<instance>``, a message per logged step holding the time
  ``t`` [s] and the instance's logged variables, in one of two encodings (run file
  ``[log] encoding``):

  - ``cdr`` (the default): ROS 2 messages, schema encoding ``ros2msg`` (``float64 t``, then one
    ``float64`` field per variable -- ``int64`` / ``uint64`` for 64-bit integers, which a double
    does not hold exactly -- schema name ``amb_cosim/msg/<Instance>``), message encoding ``cdr``
    (little-endian encapsulation header ``00 01 00 00``, then the 8-byte fields: 4 + 8 n bytes;
    the channel metadata ``types`` lists the field types where one is not ``float64``, in field
    order); Foxglove and PlotJuggler decode it without configuration. ROS 2 field names are
    lowercase identifiers, so a variable name is lowercased and cleaned (``V_up_1x`` ->
    ``v_up_1x``, clashes numbered); the channel metadata ``fields`` lists the variable names in
    field order, ``units`` and ``descriptions`` map them, and :mod:`.readback` uses the names;
  - ``json``: ``{"t": .., <var>: ..}`` with a titled jsonschema (units and descriptions; 64-bit
    integers as JSON integers, ``integer`` in the schema, and the metadata ``types`` maps them);

* ``log_time = publish_time =`` simulation time in integer nanoseconds, non-decreasing;
* events on ``/events`` with the ``foxglove.Log`` schema;
* metadata record ``run`` (tool version, system hash, wall-clock start) at the start and
  ``summary`` (status, steps, wall time, real-time factor) at the end;
* the .ssd, the run file and its input tables as attachments;
* the file is always finished (summary section written), also when the run fails; when the
  file itself cannot be written (disk full, file size limit), the recorder raises
  :class:`OutputFailure` at that step, stops writing, and leaves the chunks written so far
  (``amb-cosim recover`` makes a valid file of them);
* what a killed process leaves (SIGKILL, a crash inside an FMU): the header, the ``run``
  metadata and the attachments are in the file when the recording starts, the schemas and
  channels with the first point's messages before the first step, and every chunk reaches the
  operating system when it is complete. A chunk is complete at ``chunk_size`` bytes, or when
  it would span ``chunk_seconds`` of simulated time, or after ``chunk_seconds`` of wall time
  (seen within 32 points), whichever comes first: a kill loses at most that much.
"""

from __future__ import annotations

import hashlib
import json
import math
import platform
import re
import struct
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import OutputFailure, UserError, mark_step
from .mcap_file import McapFile, message_dtype, message_template
from .observer import Channel, Observer, RunInfo, RunResult

LEVELS = {"DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}

FOXGLOVE_LOG_SCHEMA = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
            },
        },
        "level": {
            "title": "foxglove.LogLevel",
            "description": "Log level",
            "oneOf": [{"title": k, "const": v} for k, v in [("UNKNOWN", 0)] + list(LEVELS.items())],
        },
        "message": {"type": "string"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
        # ours, on an FMU's own log lines (name: the instance)
        "category": {"type": "string", "description": "the FMU's log category"},
        "status": {"type": "string", "description": "FMI status of the log line: OK, Warning, Discard, Error, Fatal"},
    },
}


ENCODINGS = ("cdr", "json")
CDR_HEADER = b"\x00\x01\x00\x00"  # encapsulation: plain CDR, little endian


def ros2_field_names(names: list[str]) -> list[str]:
    """ROS 2 field names (``[a-z][a-z0-9_]*``, no ``__``, no trailing ``_``) for variable names,
    unique in order: lowercased, other characters to ``_``, a leading non-letter prefixed with
    ``f_``, a clash numbered ``_2``, ``_3``."""
    out, seen = [], set()
    for n in names:
        f = re.sub(r"_+", "_", re.sub(r"[^a-z0-9_]", "_", n.lower())).strip("_") or "f"
        if not f[0].isalpha():
            f = "f_" + f
        base, k = f, 2
        while f in seen:
            f, k = f"{base}_{k}", k + 1
        seen.add(f)
        out.append(f)
    return out


def comment_text(text: str) -> str:
    """``text`` as the rest of one ros2msg comment line: every character that is not printable
    (line breaks of any kind, tabs, other control characters) written as its Python escape
    (``\\n``, ``\\x1b``, ``\\u2028``), so that a parser reading the schema line by line sees one
    line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii") for c in text)


def ros2_type_name(instance: str) -> str:
    """``amb_cosim/msg/<Instance>``: the instance name as a ROS 2 type name (CamelCase)."""
    camel = "".join(w[:1].upper() + w[1:] for w in re.split(r"[^A-Za-z0-9]+", instance) if w)
    return f"amb_cosim/msg/{camel if camel[:1].isalpha() else 'I' + camel}"


def ns(t: float) -> int:
    """Simulation time [s] -> integer nanoseconds (MCAP log/publish time)."""
    return int(round(t * 1e9))


@dataclass(frozen=True)
class ChannelSchema:
    """How one instance's logged outputs are published, in the recording and in the live view:
    topic, schema (name, encoding, text), message encoding, channel metadata, and ``pack(t,
    values) -> bytes`` (a point's message)."""

    topic: str
    schema_name: str
    schema_encoding: str  # ros2msg | jsonschema
    schema: bytes
    message_encoding: str  # cdr | json
    metadata: dict[str, str]
    pack: Callable[[float, list], bytes]


#: the ROS 2 field types of a recorded message: (struct code, numpy dtype), 8 bytes each
FIELD_TYPES = {"float64": ("d", "<f8"), "int64": ("q", "<i8"), "uint64": ("Q", "<u8")}
#: FMI types that a float64 does not hold exactly (every other one it does), as field types
EXACT_TYPES = {"Int64": "int64", "UInt64": "uint64"}


def field_types(ch: Channel) -> list[str]:
    """The ROS 2 type of each logged variable of ``ch`` (doubles, then the others): ``int64`` /
    ``uint64`` for 64-bit integers, ``float64`` for every other type (exact for them all)."""
    extra = [EXACT_TYPES.get(t, "float64") for t in ch.extra_types] or ["float64"] * len(ch.extra_names)
    return ["float64"] * len(ch.names) + extra


def channel_schema(ch: Channel, encoding: str) -> ChannelSchema:
    """The channel of one instance's logged outputs in ``encoding`` (see the module docstring)."""
    names = ch.names + ch.extra_names
    units = ch.units + ch.extra_units
    descriptions = ch.descriptions + ch.extra_descriptions
    types = field_types(ch)
    exact = any(t != "float64" for t in types)  # then the channel metadata names the types
    if encoding == "cdr":
        fields = ros2_field_names(["t"] + names)
        lines = [
            "# amb-cosim: one logged step of instance " + comment_text(ch.instance),
            "float64 t  # simulation time [s]",
        ]
        lines += [
            f"{ty} {f}  # {comment_text(f'{n}: {d} [{u or 1}]')}"
            for ty, f, n, u, d in zip(types, fields[1:], names, units, descriptions)
        ]
        packer = struct.Struct("<d" + "".join(FIELD_TYPES[t][0] for t in types)).pack
        return ChannelSchema(
            f"/{ch.instance}",
            ros2_type_name(ch.instance),
            "ros2msg",
            ("\n".join(lines) + "\n").encode(),
            "cdr",
            {
                "fields": json.dumps(["t"] + names),
                "units": json.dumps(dict(zip(names, units))),
                "descriptions": json.dumps(dict(zip(names, descriptions))),
                **({"types": json.dumps(["float64"] + types)} if exact else {}),
            },
            lambda t, vals: CDR_HEADER + packer(t, *vals),
        )
    props = {"t": {"type": "number", "description": "simulation time [s]"}}
    for n, u, d, ty in zip(names, units, descriptions, types):
        kind = "integer" if ty != "float64" else "number"
        props[n] = {"type": kind, "description": f"{d} [{u or '1'}]".strip()}
    schema = {"title": f"amb_cosim.{ch.instance}", "type": "object", "properties": props}
    # 17 significant digits round-trip every double exactly, and '%.17g' is faster than
    # repr's shortest form; valid JSON for finite values (the master stops on non-finite);
    # 64-bit integers as integers
    fmt = (
        "{"
        + ",".join(['"t":%.17g'] + [f'"{n}":%{"d" if ty != "float64" else ".17g"}' for n, ty in zip(names, types)])
        + "}"
    )
    return ChannelSchema(
        f"/{ch.instance}",
        f"amb_cosim.{ch.instance}",
        "jsonschema",
        json.dumps(schema).encode(),
        "json",
        {
            "units": json.dumps(dict(zip(names, units))),
            **({"types": json.dumps(dict(zip(names, types)))} if exact else {}),
        },
        lambda t, vals: (fmt % (t, *vals)).encode(),
    )


def cdr_dtype(values: int) -> np.dtype:
    """The packed layout of a cdr message of ``values`` doubles: fields ``cdr`` (the encapsulation
    header), ``t`` (the time [s]) and ``v`` (the values)."""
    return np.dtype([("cdr", "u1", (4,)), ("t", "<f8"), ("v", "<f8", (values,))])


def cdr_template(values: int) -> np.ndarray:
    """A :func:`cdr_dtype` message with its encapsulation header (time and values zero)."""
    message = np.zeros(1, cdr_dtype(values))
    message["cdr"] = np.frombuffer(CDR_HEADER, np.uint8)
    return message


def cdr_items(at: int, columns: np.ndarray) -> tuple[list[tuple[int, int]], list[int]]:
    """Where a point's items go in a :func:`cdr_dtype` message of the row ``columns`` that starts
    at byte ``at`` of a record (as :attr:`.observer.RunInfo.row_layout` takes them): (the values
    as (offset, column), the time's offset)."""
    return [(at + 12 + 8 * j, int(c)) for j, c in enumerate(columns)], [at + 4]


def channel_columns(column, buf, idx, xbuf, xidx) -> np.ndarray:
    """The compiled loop's row columns of one channel (``column(buffer)``: where an output buffer
    starts): its doubles (``idx``: their indices in ``buf``, or the count that leads it), then its
    other values (``xidx`` in ``xbuf``), which the rows hold as doubles too."""
    cols = column(buf) + (np.arange(idx) if idx.__class__ is int else np.asarray(idx, int))
    return np.concatenate([cols, column(xbuf) + np.asarray(xidx, int)]) if xidx else cols


def log_message(lt: int, level: str, message: str, origin: dict[str, str] | None = None) -> bytes:
    """An event as a ``foxglove.Log`` JSON message at log time ``lt`` [ns]; an FMU's log line
    (``origin``) is named by its instance and carries its category and FMI status."""
    sec, nsec = divmod(lt, 1_000_000_000)
    msg = {
        "timestamp": {"sec": sec, "nsec": nsec},
        "level": LEVELS[level],
        "message": message,
        "name": "amb-cosim",
        "file": "",
        "line": 0,
        **(origin or {}),
    }
    return json.dumps(msg).encode()


class McapRecorder(Observer):
    """Writes the logged channels of a run to ``path``."""

    records = True

    def __init__(
        self,
        path: Path | str,
        attachments: dict[str, Path] | None = None,
        chunk_size: int = 1024 * 1024,
        encoding: str = "cdr",
        chunk_seconds: float = 1.0,
    ):
        """``chunk_size`` [B, uncompressed] and ``chunk_seconds`` [s of simulated and of wall
        time]: a chunk is written when one is reached (a killed run loses at most the chunk
        being filled);
        ``encoding``: ``cdr`` or ``json`` (see the module docstring)."""
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding must be one of {', '.join(ENCODINGS)}, got {encoding!r}")
        self.encoding = encoding
        if encoding == "cdr":  # blocks of the compiled loop at once (json: point by point)
            self.sample_rows = self._sample_rows
        self.path = Path(path)
        self.chunk_size = chunk_size
        self.chunk_seconds = chunk_seconds
        self.attachments = attachments or {}
        self._f: Any = None  # the open file while recording
        self._w: McapFile | None = None
        self._block: tuple[np.dtype, Any] | None = None  # the compiled loop's blocks: their record layout

    def start(self, run: RunInfo) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._f = open(self.path, "wb")
        except OSError as e:
            raise UserError(f"output {self.path}: cannot write ({e.strerror})") from None
        self.error: str | None = None  # why writing failed (the file is then left as it is)
        self._t = run.t0
        self._realtime = getattr(run.config, "realtime", None)  # pacing factor, for the summary
        self._row_layout = run.row_layout
        try:
            self._start(run)
            assert self._w is not None
            self._w.sync()  # the header, metadata and attachments: in the file from now on
        except OSError as e:
            self._failed(e)

    def _failed(self, e: OSError) -> None:
        """Stop writing after a write error; raise it as :class:`OutputFailure`."""
        self.error = f"output {self.path}: write failed at t = {self._t:.9g} s ({e.strerror or e})"
        if self._w is not None:
            self._w.abandon()
        self._w = None
        try:
            if self._f is not None:
                self._f.close()
        except OSError:
            pass  # the buffered tail cannot be written either
        raise OutputFailure(self.error) from None

    def _start(self, run: RunInfo) -> None:
        assert self._f is not None
        w = self._w = McapFile(self._f, library=f"amb-cosim {__version__}")
        self._chans: list[tuple[Any, ...]] = []
        for ch in run.channels:
            # logged outputs lead their instance's buffer (Simulation puts them first), so one
            # C-level slice converts them; fall back to indexing otherwise
            prefix = ch.index == list(range(len(ch.index)))
            c = channel_schema(ch, self.encoding)
            sid = w.schema(c.schema_name, c.schema_encoding, c.schema)
            cid = w.channel(c.topic, c.message_encoding, sid, metadata=c.metadata)
            self._chans.append(
                (cid, c.pack, ch.buffer, len(ch.index) if prefix else ch.index, ch.extra_buffer, ch.extra_index)
            )
        sid = w.schema("foxglove.Log", "jsonschema", json.dumps(FOXGLOVE_LOG_SCHEMA).encode())
        self._log = w.channel("/events", "json", sid)
        sysfile = run.system.structure.file
        w.metadata(
            "run",
            {
                "tool": f"amb-cosim {__version__}",
                "python": platform.python_version(),
                "system": str(sysfile),
                "system_sha256": hashlib.sha256(sysfile.read_bytes()).hexdigest(),
                "run_file": str(run.config.file),
                "wall_clock_start": datetime.now(UTC).isoformat(timespec="seconds"),
                "start_time": repr(run.t0),
                "stop_time": repr(run.t0 + run.nsteps * run.h),
                "step": repr(run.h),
                "log_every": str(run.config.log_every),
                "start": run.config.start,
                "steps_per_instance": json.dumps(run.multiples),
                "fmus": json.dumps(
                    {
                        n: {"path": str(i.path), "fmiVersion": i.md.fmiVersion, "model": i.model_name}
                        for n, i in run.system.instances.items()
                    }
                ),
            },
        )
        now = _time.time_ns()
        tables = {i.table.file.name: i.table.file for i in run.config.inputs}  # the input tables it read
        for name, file in {
            sysfile.name: sysfile,
            Path(run.config.file).name: Path(run.config.file),
            **tables,
            **self.attachments,
        }.items():
            media = {".ssd": "application/xml", ".ssp": "application/zip", ".csv": "text/csv"}.get(
                Path(file).suffix, "application/toml"
            )
            w.attachment(name, media, Path(file).read_bytes(), create_time=now, log_time=0)
        self._seq = 0
        self._event_seq = 0  # the sequence numbers of /events
        self._pending: list[tuple[int, bytes]] = []  # events not written yet: (log time [ns], JSON)
        self._wall_due = self._sim_due = math.inf  # when the open chunk is written (see _next_chunk)
        self._block = None

    def _next_chunk(self, t: float) -> None:
        """Write the open chunk (the next point is at ``t`` [s]; the writer hands it to the
        operating system); the next one is written before ``chunk_seconds`` of wall or simulated
        time pass."""
        assert self._w is not None
        self._w.write_chunk()
        self._wall_due = _time.monotonic() + self.chunk_seconds
        self._sim_due = t + self.chunk_seconds

    def _by_wall_time(self, t: float) -> None:
        """Every few points: the open chunk written when its wall time is up."""
        if _time.monotonic() >= self._wall_due:
            self._next_chunk(t)

    def sample(self, t: float, k: int) -> None:
        if self._w is None:
            raise OutputFailure(self.error)
        lt = ns(t)
        w = self._w
        add = w.add_message
        try:
            if t >= self._sim_due:  # the open chunk holds chunk_seconds of simulated time
                self._next_chunk(t)
            if self._pending:  # events reported since the last point, this one's included
                self._write_events(lt, inclusive=True)
            for cid, pack, buf, idx, xbuf, xidx in self._chans:
                vals = buf[:idx] if idx.__class__ is int else [buf[i] for i in idx]
                if xidx:
                    vals = vals + [xbuf[i] for i in xidx]
                add(cid, lt, pack(t, vals), self._seq)
            self._seq += 1
            if self._seq == 1:  # the first point, in the file before the first step
                self._next_chunk(t)
                w.sync()
            elif w.open_bytes >= self.chunk_size:
                w.write_chunk()
            elif not self._seq & 31:
                self._by_wall_time(t)
        except OSError as e:
            self._t = t
            self._failed(e)

    def _sample_rows(self, ts: np.ndarray, ks: np.ndarray, rows: np.ndarray, column) -> None:
        """The cdr messages of a block of points (see :class:`.observer.Observer`): their records
        built for the whole block at once (:meth:`.McapFile.add_block`), in :meth:`sample`'s order,
        split into chunks by the same rules, each queued event after the point it came from."""
        w = self._w
        if w is None:
            raise OutputFailure(self.error)
        n = len(ts)
        if not n:
            return
        if not self._chans:  # nothing logged: the events so far
            try:
                if self._pending:
                    self._write_events(ns(ts[-1]))
                self._seq += n
                self._by_wall_time(ts[-1])
            except OSError as e:
                self._t = float(ts[-1])
                self._failed(e)
            return
        tcol = np.asarray(ts, "<f8")
        lts = np.rint(tcol * 1e9).astype(np.uint64)  # as :func:`ns`: round half to even
        ids = [ch[0] for ch in self._chans]
        if self._block is None:
            self._block = self._layout(ids, column)
        dtype, layout = self._block
        records = layout.records(rows, tcol, lts, self._seq).reshape(-1)
        per_point = dtype.itemsize
        r = 0
        try:
            while r < n:
                if ts[r] >= self._sim_due:  # the open chunk holds chunk_seconds of simulated time
                    self._next_chunk(ts[r])
                if self._pending and self._pending[0][0] < lts[r]:  # events before this point
                    self._write_events(int(lts[r]))
                stop = min(
                    n,
                    r + max(1, -(-(self.chunk_size - w.open_bytes) // per_point)),  # to the chunk size
                    max(r + 1, int(np.searchsorted(tcol, self._sim_due, "left"))),
                )
                if self._pending:
                    stop = min(stop, int(np.searchsorted(lts, np.uint64(self._pending[0][0]), "right")))
                w.add_block(records[r * per_point : stop * per_point].data, dtype, ids, lts[r:stop])
                r = stop
                if w.open_bytes >= self.chunk_size:
                    w.write_chunk()
            self._seq += n
            self._by_wall_time(ts[-1])  # (point 0, and its first chunk, came through sample)
        except OSError as e:
            self._t = float(ts[min(r, n - 1)])
            try:
                self._failed(e)
            except OutputFailure as f:
                mark_step(f, int(ks[min(r, n - 1)]))  # where the loop stops
                raise

    def _layout(self, ids: list[int], column) -> tuple[np.dtype, Any]:
        """The records of a point of the compiled loop's rows, one cdr message per channel
        (``column(buffer)``: the row column where an instance's output buffer starts)."""
        cols = [channel_columns(column, *ch[2:]) for ch in self._chans]
        dtype = message_dtype([cdr_dtype(c.size) for c in cols])
        template = message_template(dtype, ids)
        assert dtype.fields is not None
        values, times, nanoseconds, counters = [], [], [], []
        for i, c in enumerate(cols):
            template[f"data{i}"] = cdr_template(c.size)
            v, t = cdr_items(dtype.fields[f"data{i}"][1], c)
            values += v
            times += t
            at = dtype.fields[f"times{i}"][1]
            nanoseconds += [at, at + 8]  # log and publish time
            counters.append(dtype.fields[f"seq{i}"][1])
        return dtype, self._row_layout(template, values, times, nanoseconds, counters)

    def event(self, t: float, level: str, message: str, origin: dict[str, str] | None = None) -> None:
        """Queue an event for the /events channel; it is written before the next logged point
        after it (so the file stays in log-time order, also when the compiled loop's observers
        report a block's events before its rows are written), or at the end. An FMU's log line
        (``origin``) is named by its instance and carries its category and FMI status."""
        if self._w is None:  # writing failed: the event is reported, not recorded
            return
        lt = ns(t)
        self._pending.append((lt, log_message(lt, level, message, origin)))

    def _write_events(self, before: int | None = None, inclusive: bool = False) -> None:
        """Write the queued events logged before ``before`` [ns] (all if None; ``inclusive``: at it too)."""
        pending, n = self._pending, 0
        assert self._w is not None
        while n < len(pending) and (
            before is None or pending[n][0] < before or (inclusive and pending[n][0] == before)
        ):
            lt, data = pending[n]
            self._w.add_message(self._log, lt, data, self._event_seq)
            self._event_seq += 1
            n += 1
        if n:
            del pending[:n]

    def finish(self, result: RunResult) -> None:
        if self._w is None:
            return
        try:
            self._write_events()
            self._w.metadata(
                "summary",
                {
                    "status": result.status,
                    "message": result.message,
                    "steps": str(result.steps),
                    "sim_time": repr(result.sim_time),
                    "wall_time": repr(result.wall_time),
                    "real_time_factor": repr(result.real_time_factor)
                    if math.isfinite(result.real_time_factor)
                    else "inf",
                    **(
                        {
                            "realtime": repr(self._realtime),
                            "overruns": str(result.overruns),
                            "worst_lateness": repr(result.worst_lateness),
                        }
                        if self._realtime
                        else {}
                    ),
                },
            )
            self._w.finish()
            self._f.close()
        except OSError as e:  # the end cannot be written: the run's result stands,
            self.error = f"output {self.path}: could not be finished ({e.strerror or e})"  # the file is unfinished
            self._w.abandon()
            try:
                self._f.close()
            except OSError:
                pass
        finally:
            self._w = None
