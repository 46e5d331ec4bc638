"""64-bit integer outputs are recorded exactly (ROS 2 int64 / uint64 fields), in both encodings:
the Reference FMU Feedthrough (FMI 3.0) passes Int64 2^53 + 1 and UInt64 2^63 - 1 through; its
Binary output is not recorded, and the run says so."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import cli
from reference_fmus import reference_fmus
from systems import small_system

BIG_INT64 = 2**53 + 1  # the first integer a double does not hold
BIG_UINT64 = 2**63 - 1  # (a TOML integer is signed 64-bit)


@pytest.mark.parametrize("encoding", ["cdr", "json"])
def test_int64_and_uint64_outputs_are_exact(tmp_path, encoding):
    fmu = reference_fmus()["Feedthrough_3.0"]
    small_system(tmp_path, "s", {"m": fmu})
    (tmp_path / "s.toml").write_text(
        f'system = "s.ssd"\nstop_time = 0.01\nstep = 0.001\n[log]\nencoding = "{encoding}"\n'
        f"[parameters.m]\nInt64_input = {BIG_INT64}\nUInt64_input = {BIG_UINT64}\n"
    )
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "s.mcap"), "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    # what is not recorded is said, on stderr and on /events
    assert "m: outputs not recorded (only numbers and Booleans are): Binary_output (Binary)" in r.stderr
    sig = read_signals(tmp_path / "s.mcap")["/m"]
    assert sig["Int64_output"].tolist() == [BIG_INT64] * 11
    assert sig["UInt64_output"].tolist() == [BIG_UINT64] * 11
    assert sig["Int32_output"].dtype.kind == "f"  # the others stay doubles (exact for them)
    if encoding == "cdr":
        with open(tmp_path / "s.mcap", "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            msgs = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/m"])]
            schema = reader.get_summary().schemas
        text = next(s.data.decode() for s in schema.values() if s.encoding == "ros2msg")
        assert "\nint64 int64_output  #" in text and "\nuint64 uint64_output  #" in text
        assert [m.int64_output for m in msgs] == [BIG_INT64] * 11  # the mcap project's ROS 2 decoder
        assert [m.uint64_output for m in msgs] == [BIG_UINT64] * 11
