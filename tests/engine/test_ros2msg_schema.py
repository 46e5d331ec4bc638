"""The ros2msg schemas of the recording (and the live view): one line per field whatever the
FMU's descriptions and units hold, decodable by the mcap project's ROS 2 decoder."""

from __future__ import annotations

import math

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from amb_cosim.orchestrator.engine.observe.mcap_log import channel_schema, comment_text
from amb_cosim.orchestrator.engine.observe.observer import Channel

AWKWARD = ["two\nlines", "a\ttab and a \x1b escape", "line\u2028separator", "carriage\r\nreturn", "plain # hash"]


def test_descriptions_become_one_comment_line_each():
    names = [f"x{k}" for k in range(len(AWKWARD))]
    ch = Channel("inst", names, list(range(len(names))), [0.0] * len(names), ["m"] * len(names), AWKWARD)
    c = channel_schema(ch, "cdr")
    text = c.schema.decode()
    lines = text.splitlines()  # every line break Python knows, \u2028 included
    assert len(lines) == 2 + len(names)
    assert lines[0].startswith("#") and all(line.startswith("float64 ") for line in lines[1:])
    assert "two\\nlines" in text and "\\x1b" in text and "\\u2028" in text and "carriage\\r\\nreturn" in text
    assert "plain # hash" in text  # printable text is kept as it is
    decode = DecoderFactory().decoder_for("cdr", Schema(id=1, name=c.schema_name, encoding="ros2msg", data=c.schema))
    assert decode is not None
    values = [1.5, -2.0, math.pi, 0.0, 1e-300]
    msg = decode(c.pack(0.25, values))
    assert msg.t == 0.25 and [getattr(msg, n) for n in names] == values


def test_comment_text_leaves_printable_text_alone():
    assert comment_text("rotor displacement at bearing 1, x [m]") == "rotor displacement at bearing 1, x [m]"
    assert comment_text("é µm °") == "é µm °"
