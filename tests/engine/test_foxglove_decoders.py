"""Recordings decoded as the Foxglove viewer decodes them (@mcap/core, @foxglove/rosmsg and
@foxglove/rosmsg2-serialization under Node) equal our read-back, value for value: every Modelica
Reference FMU (FMI 2.0 and 3.0) alone in a run, 64-bit integers at full precision, and an FMU
whose output descriptions hold a line break, a tab and a Unicode line separator."""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.observe.mcap_log import ros2_field_names
from amb_cosim.orchestrator.engine.readback.readback import read_signals

from conftest import cli
from node_reader import decode_with_foxglove
from reference_fmus import complete_resource, reference_fmus
from systems import small_system

NAMES = ["BouncingBall", "Dahlquist", "Feedthrough", "Resource", "Stair", "VanDerPol"]
CASES = [f"{n}_{v}" for n in NAMES for v in ("2.0", "3.0")]


def recorded(tmp_path, fmu, extra: str = "") -> dict:
    """Run ``fmu`` alone for 1 s (100 steps) and return our read-back of its recording, and the path."""
    small_system(tmp_path, "s", {"m": fmu})
    (tmp_path / "s.toml").write_text(f'system = "s.ssd"\nstop_time = 1.0\nstep = 0.01\n{extra}')
    r = cli("run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "s.mcap"), "-q", cwd=tmp_path)
    assert r.returncode in (0, 1), r.stderr  # (an FMU may end its run early: exit 0 too)
    return read_signals(tmp_path / "s.mcap")


def same_values(ours: dict, theirs: dict) -> int:
    """Compare every decoded value with ours; returns how many were compared."""
    n = 0
    for topic, sig in ours.items():
        fields = ros2_field_names(list(sig))
        got = theirs[topic]
        assert got["fields"] == fields
        rows = got["rows"]
        assert len(rows) == sig["t"].size
        for j, (name, arr) in enumerate(sig.items()):
            col = [r[j] for r in rows]
            if arr.dtype.kind in "iu":  # 64-bit integers: decimal strings, exact
                assert [int(v) for v in col] == arr.tolist(), name
            else:
                np.testing.assert_array_equal(np.array(col, float), arr, err_msg=name)
            n += len(col)
    return n


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_reference_fmu_recordings_decode_in_foxglove_as_we_read_them(tmp_path, case):
    fmus = dict(reference_fmus())
    fmu = complete_resource(case.split("_")[1]) if case.startswith("Resource") else fmus[case]
    extra = ""
    if case == "Feedthrough_3.0":  # 64-bit integers beyond a double's 2^53
        extra = f"[parameters.m]\nInt64_input = {2**53 + 1}\nUInt64_input = {2**63 - 1}\n"
    ours = recorded(tmp_path, fmu, extra)
    theirs = decode_with_foxglove(tmp_path / "s.mcap")
    assert same_values(ours, theirs) > 0
    if case == "Feedthrough_3.0":
        assert theirs["/m"]["rows"][-1][theirs["/m"]["fields"].index("int64_output")] == str(2**53 + 1)


@pytest.mark.slow
def test_a_description_with_a_line_break_keeps_its_channel_decodable(tmp_path):
    """The Reference FMU Feedthrough 2.0 with descriptions holding a newline, a tab and a line
    separator (U+2028): Foxglove's schema parser reads the channel (a newline in a comment made
    it fail, and the whole channel could not be decoded) and every value equals ours."""
    src = reference_fmus()["Feedthrough_2.0"]
    fmu = tmp_path / "Feedthrough.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text = re.sub(r'(name="Float64_continuous_output")', r'\1 description="two&#10;lines"', text, count=1)
                text = re.sub(
                    r'(name="Int32_output")', r'\1 description="a&#9;tab and a line&#8232;separator"', text, count=1
                )
                assert "two&#10;lines" in text and "&#8232;" in text
                data = text.encode()
            zout.writestr(item, data)
    ours = recorded(tmp_path, fmu)
    theirs = decode_with_foxglove(tmp_path / "s.mcap")
    assert same_values(ours, theirs) > 0
