"""Read an MCAP file written by a run back: channels, signals, duration, the run summary."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from .errors import UserError
from .summary import Stats


def _reader(f):
    try:
        return make_reader(f)
    except Exception as e:
        raise UserError(f"not an MCAP file: {e}") from None


def read_signals(path: Path | str, topics: list[str] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """{topic: {field: array}} of every JSON channel except /events ("t" included), or of ``topics``."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"MCAP file not found: {path}")
    data: dict[str, dict[str, list]] = {}
    with open(path, "rb") as f:
        for schema, channel, message in _reader(f).iter_messages(topics=topics):
            if channel.topic == "/events" or channel.message_encoding != "json":
                continue
            d = data.setdefault(channel.topic, {})
            for k, v in json.loads(message.data).items():
                d.setdefault(k, []).append(v)
    return {t: {k: np.asarray(v, float) for k, v in d.items()} for t, d in data.items()}


def read_events(path: Path | str) -> list[dict]:
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, c, m in _reader(f).iter_messages(topics=["/events"])]


def info(path: Path | str) -> dict:
    """Channels, signals, duration, metadata and the summary recomputed from the messages."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"MCAP file not found: {path}")
    with open(path, "rb") as f:
        r = _reader(f)
        summary = r.get_summary()
        if summary is None:
            raise UserError(f"{path}: the file has no summary section (the run did not finish writing it)")
        meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
        attachments = [a.name for a in r.iter_attachments()]
        stats = summary.statistics
        channels = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas.get(ch.schema_id)
            props = json.loads(schema.data).get("properties", {}) if schema else {}
            channels[ch.topic] = {"messages": stats.channel_message_counts.get(cid, 0) if stats else None,
                                  "schema": schema.name if schema else "",
                                  "signals": {k: v.get("description", "") for k, v in props.items()}}
    run = meta.get("run", {})
    step = float(run.get("step", "nan"))
    every = int(run.get("log_every", "1"))
    st = Stats(dt_log=step * every)
    for topic, sig in read_signals(path).items():
        names = [k for k in sig if k != "t"]
        tracked = st.track(topic.lstrip("/"), names)
        if tracked:
            arr = np.column_stack([sig[n] for n in names])
            for i, kind, key in tracked:
                col = arr[:, i]
                if kind == "peak":
                    st.peak[key] = float(np.max(np.abs(col)))
                else:
                    st.sat_time[key] = float(np.count_nonzero(col >= 0.5) * st.dt_log)
    s = meta.get("summary", {})
    t0 = stats.message_start_time / 1e9 if stats else 0.0
    t1 = stats.message_end_time / 1e9 if stats else 0.0
    return {
        "file": str(path), "channels": channels, "attachments": attachments, "metadata": meta,
        "duration": t1 - t0, "start": t0, "end": t1,
        "status": s.get("status", "unknown"), "message": s.get("message", ""),
        "steps": int(s.get("steps", "0")), "step": step,
        "sim_time": float(s.get("sim_time", t1 - t0)),
        "wall_time": float(s["wall_time"]) if "wall_time" in s else None,
        "real_time_factor": float(s.get("real_time_factor", "nan")),
        "peak": st.peak, "sat_time": st.sat_time,
        "events": [e["message"] for e in read_events(path)],
    }
