"""Binary MCAP logging (ROS 2 ``ros2msg`` schemas, ``cdr`` messages), the default: the same run
recorded in both encodings decodes to identical arrays, through our reader, through the
independent Python decoder of ROS 2 MCAP (mcap-ros2-support) and through the TypeScript reader
@mcap/core under Node; the file is complete and its times are the simulation's."""

import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from amb_cosim.orchestrator.amb.runtime.amb_stats import recorded_figures
from amb_cosim.orchestrator.engine.observe.mcap_log import ros2_field_names, ros2_type_name
from amb_cosim.orchestrator.engine.readback.readback import info, read_signals

from conftest import cli, hammer_toml

#: (on one worker: its tests share the recordings)
pytestmark = pytest.mark.xdist_group("binary-logging")


@pytest.fixture(scope="module")
def recordings(tmp_path_factory, fmu_dir):
    """The short hammer recorded as cdr (the default) and as json."""
    d = tmp_path_factory.mktemp("enc")
    out = {}
    for enc in ("cdr", "json"):
        run = d / f"{enc}.toml"
        text = hammer_toml(stop=0.02)
        run.write_text(text + ("" if enc == "cdr" else '[log]\nencoding = "json"\n'))
        r = cli("run", str(run), "-o", str(d / f"{enc}.mcap"), "-q")
        assert r.returncode == 0, r.stderr
        out[enc] = d / f"{enc}.mcap"
    return out


def test_ros2_names():
    assert ros2_field_names(["t", "V_up_1x", "v_up_1x", "der(x)", "1st", "a__b_"]) == [
        "t",
        "v_up_1x",
        "v_up_1x_2",
        "der_x",
        "f_1st",
        "a_b",
    ]
    assert ros2_type_name("rotor") == "amb_cosim/msg/Rotor" and ros2_type_name("my_plant2") == "amb_cosim/msg/MyPlant2"


def test_both_encodings_decode_to_identical_arrays(recordings):
    a, b = read_signals(recordings["cdr"]), read_signals(recordings["json"])
    assert a.keys() == b.keys() == {"/rotor", "/actuator", "/controller"}
    for topic in a:
        assert list(a[topic]) == list(b[topic])  # the variable names, in order
        for name in a[topic]:
            np.testing.assert_array_equal(a[topic][name], b[topic][name])
    assert np.max(np.abs(a["/rotor"]["y_1x"])) > 50e-6
    assert recordings["cdr"].stat().st_size < 0.8 * recordings["json"].stat().st_size


def test_the_ros2_decoder_reads_what_we_wrote(recordings):
    """mcap-ros2-support decodes every cdr message by its ros2msg schema; t equals the log time;
    each field equals our reader's array for the variable the channel metadata names."""
    ours = read_signals(recordings["cdr"])
    with open(recordings["cdr"], "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = r.get_summary()
        by_topic = {c.topic: c for c in summary.channels.values()}
        for topic in ("/rotor", "/actuator", "/controller"):
            c = by_topic[topic]
            assert c.message_encoding == "cdr" and summary.schemas[c.schema_id].encoding == "ros2msg"
            assert summary.schemas[c.schema_id].name == f"amb_cosim/msg/{topic[1:].capitalize()}"
        rows: dict[str, list] = {}
        for _schema, channel, message, decoded in r.iter_decoded_messages(
            topics=["/rotor", "/actuator", "/controller"]
        ):
            assert message.log_time == message.publish_time == round(decoded.t * 1e9)
            rows.setdefault(channel.topic, []).append(decoded)
    for topic, msgs in rows.items():
        names = json.loads(by_topic[topic].metadata["fields"])
        fields = ros2_field_names(names)
        assert len(msgs) == ours[topic]["t"].size
        for n, f in zip(names, fields):
            np.testing.assert_array_equal([getattr(m, f) for m in msgs], ours[topic][n])
            assert all(math.isfinite(getattr(m, f)) for m in msgs)


def test_node_mcap_core_reads_the_file(recordings):
    """@mcap/core under Node: the summary's message counts, every channel's schema and encoding,
    and every CDR message decoded by @foxglove/cdr equal to our arrays."""
    from node_reader import read_with_node

    ours = read_signals(recordings["cdr"])
    d = read_with_node(recordings["cdr"])
    assert set(d) == {"/rotor", "/actuator", "/controller", "/events"}
    assert d["/events"]["encoding"] == "json" and d["/events"]["schema"] == "foxglove.Log"
    for topic in ("/rotor", "/actuator", "/controller"):
        names = json.loads(d[topic]["metadata"]["fields"])
        vals = np.array(d[topic]["values"])
        assert d[topic]["count"] == vals.shape[0] == ours[topic]["t"].size
        assert d[topic]["schemaEncoding"] == "ros2msg" and d[topic]["encoding"] == "cdr"
        for i, n in enumerate(names):
            np.testing.assert_array_equal(vals[:, i], ours[topic][n])


def test_info_names_the_signals_with_units(recordings):
    d = info(recordings["cdr"])
    assert d["channels"]["/rotor"]["encoding"] == "cdr"
    sig = d["channels"]["/actuator"]["signals"]
    assert "V_up_1x" in sig and sig["V_up_1x"].endswith("[V]") and sig["t"] == "simulation time [s]"
    # the AMB layer's figures of a recording are the same from either encoding
    json_info = info(recordings["json"])
    assert recorded_figures(recordings["cdr"], d)["peak"] == recorded_figures(recordings["json"], json_info)["peak"]


def test_a_bad_encoding_is_one_line(tmp_path):
    run = tmp_path / "r.toml"
    run.write_text(hammer_toml(stop=0.01) + '[log]\nencoding = "xml"\n')
    r = cli("run", str(run))
    assert r.returncode == 2 and "log.encoding" in r.stderr and "Traceback" not in r.stderr
