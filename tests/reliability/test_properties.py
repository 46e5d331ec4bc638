"""Property-based tests (hypothesis): hostile run files, ``.ssd`` documents, MCAP files, machine
folders, shaft files, sweep files and command lines never raise an uncaught exception. Each case
ends as a valid result or one clean :class:`UserError` line (an FMU that refuses a value:
:class:`FmuFailure`; a command line: exit code 0 or 2); any other exception fails the test.

10,520 generated cases in all: 1,520 run files (120 of them run through our FMUs), 1,000 .ssd
documents (400 of them loaded and stepped with a real FMU), 500 damaged recordings, 2,500
machine.toml files, 1,500 shaft files (assembled and reduced), 2,500 sweep files (their points
made) and 1,000 command lines. Deterministic
(``derandomize``): CI sees the same cases on every run; set ``AMB_COSIM_PROPERTY_SCALE`` (e.g. 5)
locally to explore more cases with a fresh random seed. The module prints what the cases ended as.
"""

from __future__ import annotations

import collections
import functools
import os
import string
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.errors import FmuFailure, UserError
from amb_cosim.orchestrator.engine.load.ssp import read_ssd
from amb_cosim.orchestrator.engine.observe.mcap_log import McapRecorder
from amb_cosim.orchestrator.engine.readback.readback import info, read_events, read_signals
from amb_cosim.orchestrator.engine.readback.recover import recover
from amb_cosim.orchestrator.engine.run import load, run_file

from conftest import LANTTO, build_python_fmu
from gain_fmu import GAIN
from systems import inside

SCALE = float(os.environ.get("AMB_COSIM_PROPERTY_SCALE", "1"))


def cases(n: int):
    return settings(
        max_examples=int(n * SCALE),
        deadline=None,
        derandomize=SCALE == 1,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large],
    )


def one_line(e: Exception) -> None:
    msg = str(e)
    assert msg and "\n" not in msg and "Traceback" not in msg, repr(msg)


OUTCOMES = collections.Counter()  # what the random runs ended as (printed at the end of the module)


@pytest.fixture(scope="module", autouse=True)
def report_outcomes():
    yield
    if OUTCOMES:
        print(f"\nrandom cases: {dict(OUTCOMES)}")


# ---- run files ------------------------------------------------------------------------------

HAMMER = tomllib.loads((LANTTO / "hammer.toml").read_text())
HAMMER["system"] = (LANTTO / "system.ssd").as_posix()
#: names a run file may use, for added keys that reach past the unknown-key check
KEYS = [
    "system",
    "start_time",
    "stop_time",
    "step",
    "start",
    "coupling",
    "algebraic_loops",
    "loop_tolerance",
    "loop_max_iterations",
    "settle",
    "steps",
    "swap",
    "parameters",
    "events",
    "log",
    "output",
    "limits",
    "every",
    "variables",
    "file",
    "max_gigabytes",
    "kind",
    "target",
    "time",
    "amplitude",
    "duration",
    "value",
    "frequency",
    "phase_deg",
    "until",
    "from",
    "outputs",
    "tolerance",
    "window",
    "time_limit",
    "rotor",
    "actuator",
    "controller",
    "linear",
    "gain",
    "rotor.y_1x",
    "rotor.y_*",
    "V_max",
    "i_max",
]

scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e300, 1e-5, 0.3, 1.0, 2.0, -1.0]),
    st.text(max_size=12),
    st.sampled_from(
        ["", "rotor.Fd_1x", "impulse", "sine", "jacobi", "rest", "settle", "x.mcap", "*.*", "../x.fmu", "/"]
    ),
)
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=3),
    st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=6), scalars, max_size=3),
)


def positions(doc, prefix=()):
    """Every (path) into a nested dict/list document, the root included."""
    yield prefix
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        yield from positions(v, prefix + (k,))


def at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def mutate(data, doc: dict) -> dict:
    """Apply 1-4 random edits (set, delete, add a key, rename a key) to a copy of ``doc``."""
    doc = tomllib.loads(tomli_w.dumps(doc))
    for _ in range(data.draw(st.integers(1, 4))):
        path = data.draw(st.sampled_from(list(positions(doc))))
        op = data.draw(st.sampled_from(["set", "delete", "add", "rename"]))
        parent, key = (at(doc, path[:-1]), path[-1]) if path else (None, None)
        if op == "set" and parent is not None:
            parent[key] = data.draw(values)
        elif op == "delete" and parent is not None:
            del parent[key]
        elif op == "add" and isinstance(at(doc, path), dict):
            at(doc, path)[data.draw(st.sampled_from(KEYS) | st.text(max_size=8))] = data.draw(values)
        elif op == "rename" and isinstance(parent, dict):
            new = data.draw(st.text(string.ascii_lowercase + "_", min_size=1, max_size=len(str(key)) + 1))
            parent[new] = parent.pop(key)
    return doc


def text_of(data, doc: dict) -> str:
    """The TOML text of ``doc``, sometimes cut or with inserted characters."""
    text = tomli_w.dumps(doc)
    edit = data.draw(st.sampled_from(["none", "none", "cut", "insert"]))
    if edit != "none" and text:
        i = data.draw(st.integers(0, len(text)))
        text = text[:i] if edit == "cut" else text[:i] + data.draw(st.text(max_size=4)) + text[i:]
    return text


@cases(1400)
@given(data=st.data())
def test_random_run_files_are_read_or_refused_in_one_line(data, tmp_path):
    p = tmp_path / "r.toml"
    p.write_text(text_of(data, mutate(data, HAMMER)))
    try:
        cfg = read_run(p)
    except UserError as e:
        one_line(e)
        OUTCOMES["run file refused"] += 1
        return
    OUTCOMES["run file read"] += 1
    assert cfg.stop_time > cfg.start_time and cfg.step > 0 and cfg.log_every >= 1


def plausible_run(data) -> dict:
    """A short levitated-hammer run file with random but mostly well-typed choices (parameters,
    events of every kind on inputs, parameters and outputs, logging, limits, step multiples,
    start and coupling), to reach past the schema into loading, initializing and stepping."""
    pick = lambda *xs: data.draw(st.sampled_from(xs))
    doc = {
        "system": HAMMER["system"],
        "stop_time": 0.002,
        "step": pick(1e-5, 2e-5, 1e-4),
        "start": pick("levitated", "levitated", "rest", "settle", "nope"),
        "coupling": pick("gauss-seidel", "jacobi"),
        "settle": {"time_limit": 0.05},
        "parameters": {},
        "events": [],
        "log": {"every": data.draw(st.integers(1, 10))},
    }
    params = {
        ("controller", "gain"): st.floats(-5, 20),
        ("controller", "Ts"): st.sampled_from([1e-5, 2e-5, 0.0, -1.0]),
        ("controller", "design"): st.sampled_from(["eq34", "nope", ""]),
        ("actuator", "linear"): st.booleans(),
        ("actuator", "V_max"): st.floats(-10, 400),
        ("rotor", "g"): st.floats(-20, 20),
        ("rotor", "nope"): st.just(1.0),
        ("actuator", "F_1x"): st.just(0.0),
        ("actuator", "i_max"): st.just(""),
    }
    for inst, name in data.draw(st.lists(st.sampled_from(sorted(params)), max_size=3, unique=True)):
        doc["parameters"].setdefault(inst, {})[name] = data.draw(params[(inst, name)])
    targets = ["rotor.Fd_1x", "rotor.Fd_2y", "rotor.Omega", "controller.gain", "rotor.y_1x", "actuator.V_max", "nope.x"]
    for _ in range(data.draw(st.integers(0, 3))):
        kind = pick("impulse", "step", "ramp", "sine", "parameter")
        e = {"kind": kind, "target": pick(*targets), "time": data.draw(st.floats(0, 0.002))}
        amp, dur = data.draw(st.floats(-1e4, 1e4)), data.draw(st.floats(1e-5, 1e-3))
        e.update(
            {
                "impulse": {"amplitude": amp, "duration": dur},
                "step": {"value": amp},
                "ramp": {"value": amp, "duration": dur},
                "parameter": {"value": data.draw(st.floats(-5, 20))},
                "sine": {"amplitude": amp, "frequency": data.draw(st.floats(0, 5000))},
            }[kind]
        )
        doc["events"].append(e)
    if data.draw(st.booleans()):
        doc["log"]["variables"] = {pick("rotor", "actuator", "nope"): [pick("y_*", "F_*", "i_*", "zz*")]}
    if data.draw(st.booleans()):
        doc["limits"] = {pick("rotor.y_*", "actuator.F_*", "rotor.zz"): data.draw(st.floats(1e-7, 1e4))}
    if data.draw(st.booleans()):
        doc["steps"] = {pick("controller", "actuator", "nope"): data.draw(st.integers(1, 3))}
    return doc


@pytest.mark.slow
@cases(120)
@given(data=st.data())
def test_random_run_files_run_or_stop_cleanly(data, tmp_path, fmu_dir):
    """Random short hammer runs through our real FMUs: a valid recording or one clean error."""
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions

    p = tmp_path / "r.toml"
    p.write_text(tomli_w.dumps(plausible_run(data)))
    try:
        summary, out = run_file(p, tmp_path / "r.mcap", extensions=amb_extensions(2, quiet=True), warn=None)
    except (UserError, FmuFailure) as e:
        one_line(e)
        OUTCOMES["refused"] += 1
        return
    OUTCOMES[summary["status"]] += 1
    assert summary["status"] in ("ok", "diverged") and info(out)["status"] == summary["status"]


# ---- .ssd documents -------------------------------------------------------------------------

SHIPPED_SSD = (LANTTO / "system.ssd").read_text()


@cases(600)
@given(data=st.data())
def test_random_edits_of_an_ssd_are_read_or_refused(data, tmp_path):
    """The shipped .ssd with slices deleted, duplicated or replaced by random text."""
    text = SHIPPED_SSD
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 200)))
        op = data.draw(st.sampled_from(["delete", "duplicate", "replace"]))
        mid = {
            "delete": "",
            "duplicate": text[i:j] * 2,
            "replace": data.draw(st.text(alphabet=st.sampled_from('<>/="ab :-1.e\n'), max_size=12)),
        }[op]
        text = text[:i] + mid + text[j:]
    p = tmp_path / "s.ssd"
    p.write_text(text)
    try:
        s = read_ssd(p)
    except UserError as e:
        one_line(e)
        return
    assert all(c.name and c.source for c in s.components.values())


@pytest.fixture(scope="module")
def prop_gain(tmp_path_factory):
    return build_python_fmu(
        GAIN.replace("class Gain", "class PropGain"), "amb_prop_gain", tmp_path_factory.mktemp("prop_gain"), "PropGain"
    )


NAMES = st.sampled_from(["g1", "g2", "g3"] * 4 + ["", "g 1", "&amp;"])
VARS = st.sampled_from(["u", "y", "k", "b", "tag", "tagged"] * 3 + ["nope", ""])


def ssd_document(data, fmu: str, elsewhere: Path) -> str:
    """A random SSP 1.0 system of Gain FMUs: random names, sources (mostly ``fmu``, relative to the
    .ssd; the same FMU ``elsewhere``, outside the .ssd's folder), connectors, connections and typed
    parameter values (well-formed XML; the values may be anything)."""
    sources = st.sampled_from(
        [fmu] * 8 + ["missing.fmu", "/etc/passwd", "../../x.fmu", "", Path(fmu).parent.as_posix(), elsewhere.as_posix()]
    )
    comps = []
    for _ in range(data.draw(st.integers(0, 3))):
        conns = "".join(
            f'<ssd:Connector name="{data.draw(VARS)}" kind="{data.draw(st.sampled_from(["input", "output", "parameter"] * 3 + ["bogus"]))}"/>'
            for _ in range(data.draw(st.integers(0, 2)))
        )
        params = "".join(
            f'<ssv:Parameter name="{data.draw(VARS)}"><ssv:{data.draw(st.sampled_from(["Real"] * 6 + ["Integer", "Boolean", "String", "Enum"]))} '
            f'value="{data.draw(st.sampled_from(["1.5", "2", "-0.5"] * 4 + ["true", "nan", "inf", "", "x", "1e400", "-0"]))}"/></ssv:Parameter>'
            for _ in range(data.draw(st.integers(0, 3)))
        )
        comps.append(
            f'<ssd:Component name="{data.draw(NAMES)}" source="{data.draw(sources)}">'
            f"<ssd:Connectors>{conns}</ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding>"
            f'<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{params}'
            f"</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
            f"</ssd:ParameterBindings></ssd:Component>"
        )
    links = "".join(
        f'<ssd:Connection startElement="{data.draw(NAMES)}" startConnector="{data.draw(VARS)}" '
        f'endElement="{data.draw(NAMES)}" endConnector="{data.draw(VARS)}"/>'
        for _ in range(data.draw(st.integers(0, 3)))
    )
    return (
        '<?xml version="1.0"?><ssd:SystemStructureDescription '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">'
        f'<ssd:System name="p"><ssd:Elements>{"".join(comps)}</ssd:Elements>'
        f"<ssd:Connections>{links}</ssd:Connections></ssd:System></ssd:SystemStructureDescription>"
    )


@pytest.mark.slow
@cases(400)
@given(data=st.data())
def test_random_ssd_systems_run_or_are_refused(data, tmp_path, prop_gain):
    """Random systems of a real FMU, loaded, initialized and stepped by the bare engine."""
    (tmp_path / "s.ssd").write_text(ssd_document(data, inside(prop_gain, tmp_path, "g").as_posix(), prop_gain))
    coupling = data.draw(st.sampled_from(["gauss-seidel", "jacobi"]))
    (tmp_path / "r.toml").write_text(f'system = "s.ssd"\nstop_time = 0.003\nstep = 0.001\ncoupling = "{coupling}"\n')
    try:
        summary, out = run_file(tmp_path / "r.toml", tmp_path / "r.mcap", warn=None)
    except (UserError, FmuFailure) as e:
        one_line(e)
        OUTCOMES["ssd refused"] += 1
        return
    OUTCOMES["ssd ran"] += 1
    assert summary["status"] == "ok" and summary["steps"] == 3
    assert info(out)["status"] == "ok"


def test_a_billion_laughs_ssd_is_refused(tmp_path):
    """Entity expansion (expat's amplification limit) ends as one line, not a 3 GB document."""
    ents = '<!ENTITY a0 "ha">' + "".join(f'<!ENTITY a{i} "{f"&a{i - 1};" * 10}">' for i in range(1, 10))
    (tmp_path / "b.ssd").write_text(f'<?xml version="1.0"?><!DOCTYPE d [{ents}]><d>&a9;</d>')
    with pytest.raises(UserError, match="not well-formed XML") as e:
        read_ssd(tmp_path / "b.ssd")
    one_line(e.value)


# ---- MCAP files -----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recording(tmp_path_factory, prop_gain):
    """A real recording of several chunks (5,000 steps of two Gain FMUs, 64 KiB chunks), and its signals."""
    d = tmp_path_factory.mktemp("rec")
    gain = inside(prop_gain, d, "g").as_posix()
    comp = (
        '<ssd:Component name="{n}" source="{s}"><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
        '<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="0.5"/>'
        "</ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
        "</ssd:ParameterBindings></ssd:Component>"
    )
    (d / "s.ssd").write_text(
        '<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="rec"><ssd:System name="rec">'
        f"<ssd:Elements>{comp.format(n='g1', s=gain)}{comp.format(n='g2', s=gain)}</ssd:Elements><ssd:Connections>"
        '<ssd:Connection startElement="g1" startConnector="y" endElement="g2" endConnector="u"/></ssd:Connections>'
        "</ssd:System></ssd:SystemStructureDescription>"
    )
    (d / "r.toml").write_text(
        'system = "s.ssd"\nstop_time = 0.5\nstep = 1e-4\n[[events]]\nkind = "sine"\n'
        'target = "g1.u"\ntime = 0.0\namplitude = 1.0\nfrequency = 7.0\n'
    )
    sim = load(read_run(d / "r.toml"))
    try:
        res = sim.run([McapRecorder(d / "full.mcap", chunk_size=64 * 1024)])  # small chunks, many of them
    finally:
        sim.system.close()
    assert res.status == "ok"
    out = d / "full.mcap"
    with open(out, "rb") as f:
        chunks = len(make_reader(f).get_summary().chunk_indexes)
    assert chunks >= 5, chunks
    return Recording(out.read_bytes(), read_signals(out))


class Recording(tuple):
    """(bytes of the file, its signals), with a short repr for hypothesis' reports."""

    def __new__(cls, data: bytes, signals: dict):
        return super().__new__(cls, (data, signals))

    def __repr__(self) -> str:
        return f"Recording({len(self[0])} bytes)"


def damaged_file_is_refused_or_read(path: Path, tmp_path: Path, full_signals) -> None:
    """info/read_events on ``path`` give a result or one line; ``recover`` a valid file whose
    messages are a prefix of the complete run, or one line."""
    for read in (info, read_events, read_signals):
        try:
            read(path)
        except UserError as e:
            one_line(e)
    fixed = tmp_path / "fixed.mcap"
    try:
        recover(path, fixed)
    except UserError as e:
        one_line(e)
        return
    with open(fixed, "rb") as f:  # a valid, indexed file
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary() is not None and "recovered" in {m.name for m in reader.iter_metadata()}
    got = read_signals(fixed)
    for topic, sig in got.items():
        n = sig["t"].size
        if topic in full_signals:
            np.testing.assert_array_equal(sig["t"], full_signals[topic]["t"][:n])


@pytest.mark.slow
@cases(300)
@given(cut=st.floats(0.0, 1.0))
def test_mcap_cut_anywhere(cut, recording, tmp_path):
    data, full = recording
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[: int(cut * len(data))])
    damaged_file_is_refused_or_read(p, tmp_path, full)


@pytest.mark.slow
@cases(200)
@given(where=st.lists(st.floats(0.0, 1.0, exclude_max=True), min_size=1, max_size=4), byte=st.integers(0, 255))
def test_mcap_with_overwritten_bytes(where, byte, recording, tmp_path):
    """Bytes overwritten anywhere (header, chunk data, index, footer): the reader must not crash;
    recovered messages that pass the chunk CRC are still a prefix of the run."""
    data, full = recording
    b = bytearray(data)
    for w in where:
        b[int(w * len(b))] = byte
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(b))
    damaged_file_is_refused_or_read(p, tmp_path, {})


# ---- machine folders, shaft files, sweep files ------------------------------------------------


@pytest.fixture(scope="module")
def machine_copy(tmp_path_factory):
    """A copy of the shipped machine folder whose machine.toml (or a sweep file in it) the cases rewrite."""
    import shutil

    d = tmp_path_factory.mktemp("machine") / "m"
    shutil.copytree(LANTTO, d)
    return d


SHIPPED_MACHINE = tomllib.loads((LANTTO / "machine.toml").read_text())


@cases(2500)
@given(data=st.data())
def test_random_machine_files_are_read_or_refused_in_one_line(data, machine_copy):
    """machine.toml mutated (values, types, deletions, added and renamed keys, cut or garbled
    text): the machine and its [analysis] settings are read, or one line names the problem."""
    from amb_cosim.models import MachineError, machine
    from amb_cosim.orchestrator.amb.analysis.analyze import AnalysisSettings

    (machine_copy / "machine.toml").write_text(text_of(data, mutate(data, SHIPPED_MACHINE)))
    try:
        m = machine(machine_copy)
        for role in m.files:
            m.load(role)
        AnalysisSettings.from_dict(m.section("analysis"))
    except (MachineError, UserError) as e:
        one_line(e)
        OUTCOMES["machine refused"] += 1
        return
    OUTCOMES["machine read"] += 1
    assert m.name and all(f.is_file() for f in m.files.values())


SHAFT_FILE = LANTTO.parent / "shafts" / "compressor.toml"
SHAFT = tomllib.loads(SHAFT_FILE.read_text())


@cases(1500)
@given(data=st.data())
def test_random_shaft_files_are_built_or_refused_in_one_line(data, tmp_path):
    """The compressor shaft file mutated: read (at most 80 elements, so that the cases stay
    quick), assembled and reduced to its modes, or one line."""
    from amb_cosim.components.fem.model import RotorFem
    from amb_cosim.orchestrator.amb.analysis.rotor_fem import read_shaft

    p = tmp_path / "shaft.toml"
    p.write_text(text_of(data, mutate(data, SHAFT)))
    try:
        sh = read_shaft(p, max_elements=80)
    except UserError as e:
        one_line(e)
        OUTCOMES["shaft refused"] += 1
        return
    try:
        modal = RotorFem.assemble(sh).reduce(2)
    except ValueError as e:  # (rotor-fem turns these into one line too)
        one_line(e)
        OUTCOMES["shaft modes refused"] += 1
        return
    OUTCOMES["shaft built"] += 1
    assert np.all(np.isfinite(modal.K)) and np.all(modal.M > 0)


SWEEP = tomllib.loads((LANTTO / "sweeps" / "uncertainty.toml").read_text())


@cases(2500)
@given(data=st.data())
def test_random_sweep_files_are_read_or_refused_in_one_line(data, machine_copy):
    """The uncertainty sweep mutated: its points made (at most 20,000), or one line."""
    from amb_cosim.orchestrator.sweeps.spec import read_sweep

    p = machine_copy / "sweeps" / "fuzzed.toml"
    p.write_text(text_of(data, mutate(data, SWEEP)))
    try:
        sw = read_sweep(p, max_points=20_000)
    except UserError as e:
        one_line(e)
        OUTCOMES["sweep refused"] += 1
        return
    OUTCOMES["sweep read"] += 1
    assert 1 <= len(sw.points) <= 20_000 and sw.run.is_file()


# ---- command-line arguments -------------------------------------------------------------------


@pytest.fixture(scope="module")
def cli_inputs(tmp_path_factory):
    """Files a random command line may name: none of them a valid input of a heavy command."""
    d = tmp_path_factory.mktemp("argv")
    (d / "empty.toml").write_text("")
    (d / "latin1.toml").write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    (d / "garbage.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)))
    (d / "folder").mkdir()
    (d / "run.toml").write_text('system = "missing.ssd"\nstop_time = 0.1\nstep = 1e-5\n')
    return [str(d / n) for n in ("empty.toml", "latin1.toml", "garbage.mcap", "folder", "run.toml", "nope.toml")]


@functools.cache
def command_parsers() -> dict:
    """{subcommand: its argument parser} (built once: the cases draw from it)."""
    from amb_cosim.orchestrator.cli.main import parser, subcommands

    return subcommands(parser())


@cases(1000)
@given(data=st.data())
def test_random_command_lines_end_in_one_line(data, cli_inputs, tmp_path):
    """A subcommand with random options (numbers: nan, inf, negative, huge; words; paths) and
    positional files that are no valid input: an exit code of 0 or 2 (usage errors included),
    never an uncaught exception."""
    import contextlib
    import io

    from amb_cosim.orchestrator.cli.main import main

    subs = command_parsers()
    # (validate takes no input: every line of it is minutes of work on the shipped data; its
    # options and output folder are tested in tests/studies/test_validation.py)
    cmd = data.draw(st.sampled_from(sorted(set(subs) - {"validate"})))
    options = sorted({s for a in subs[cmd]._actions for s in a.option_strings if s not in ("-h", "--help")})
    argv = [cmd]
    word = st.sampled_from(
        ["nan", "inf", "-inf", "-1", "0", "1", "2.5", "1e308", "99999999999999999999", "", "x", "a,b", "3,"]
        + cli_inputs
        + [str(tmp_path / "out")]
    )
    for _ in range(data.draw(st.integers(0, 4))):
        argv.append(data.draw(st.sampled_from(options)) if options else data.draw(word))
        if data.draw(st.booleans()):
            argv.append(data.draw(word))
    # (never the shipped machine or system, the defaults of --machine and describe's --system:
    # seconds of work each, which the tests of those commands do once)
    for option in ("--machine", "--system"):
        if option in options and option not in argv:
            argv += [option, data.draw(st.sampled_from(cli_inputs))]
    positionals = [a for a in subs[cmd]._actions if not a.option_strings and a.dest != "help"]
    for _ in positionals:
        argv.append(data.draw(st.sampled_from(cli_inputs)))
    out, err = io.StringIO(), io.StringIO()
    # (in a folder of the test's: what a command writes by default goes there, not where pytest runs)
    with contextlib.chdir(tmp_path), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse: usage errors (2), --version and completion (0)
            code = e.code
    OUTCOMES[f"command line exit {code}"] += 1
    assert code in (0, 2), (argv, code, err.getvalue())
    assert "Traceback" not in err.getvalue(), (argv, err.getvalue())
    if code == 2:
        lines = [x for x in err.getvalue().splitlines() if x.startswith("amb-cosim: error")]
        assert len(lines) <= 1, (argv, err.getvalue())
