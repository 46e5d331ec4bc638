"""A small pythonfmu FMU built here, ``Gain``: algebraic loops and String connections.

``Gain`` has y = k u + b (direct feedthrough) and a String output tagged = tag + "!". Twice in a
loop, y1 = k1 y2 + b1, y2 = k2 y1 + b2 has the exact solution y1 = (b1 + k1 b2) / (1 - k1 k2): the
loop is reported with its cycle, or solved by fixed-point iteration (run-file option).
"""

import pytest

from conftest import build_python_fmu, cli, simulate
from gain_fmu import GAIN
from systems import inside


@pytest.fixture(scope="module")
def gain_fmu(tmp_path_factory):
    return build_python_fmu(GAIN, "amb_test_gain", tmp_path_factory.mktemp("gain"), "Gain")


def loop_system(tmp_path, gain_fmu, extra: str, k1=0.5, b1=1.0, k2=-0.8, b2=2.0, closed=True):
    def comp(name, k, b):
        return (
            f'<ssd:Component name="{name}" source="{inside(gain_fmu, tmp_path, name).as_posix()}"><ssd:ParameterBindings><ssd:ParameterBinding>'
            f'<ssd:ParameterValues><ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>'
            f'<ssv:Parameter name="k"><ssv:Real value="{k}"/></ssv:Parameter>'
            f'<ssv:Parameter name="b"><ssv:Real value="{b}"/></ssv:Parameter>'
            f"</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
            f"</ssd:ParameterBindings></ssd:Component>"
        )

    (tmp_path / "loop.ssd").write_text(
        '<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="loop">'
        f'<ssd:System name="loop"><ssd:Elements>{comp("g1", k1, b1)}{comp("g2", k2, b2)}</ssd:Elements><ssd:Connections>'
        '<ssd:Connection startElement="g1" startConnector="y" endElement="g2" endConnector="u"/>'
        + (
            '<ssd:Connection startElement="g2" startConnector="y" endElement="g1" endConnector="u"/>'
            if closed
            else '<ssd:Connection startElement="g1" startConnector="tagged" endElement="g2" endConnector="tag"/>'
        )
        + "</ssd:Connections></ssd:System></ssd:SystemStructureDescription>"
    )
    p = tmp_path / "loop.toml"
    p.write_text(f'system = "loop.ssd"\nstop_time = 0.05\nstep = 0.01\n{extra}')
    return p


def test_algebraic_loop_is_reported_with_its_cycle(tmp_path, gain_fmu, fmu_dir):
    r = cli("run", str(loop_system(tmp_path, gain_fmu, "")))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    for needle in ("algebraic loop", "g1, g2", "g1.y -> g2.u", "g2.y -> g1.u", 'algebraic_loops = "iterate"'):
        assert needle in r.stderr, r.stderr


def test_algebraic_loop_solved_by_fixed_point_iteration(tmp_path, gain_fmu, fmu_dir):
    k1, b1, k2, b2 = 0.5, 1.0, -0.8, 2.0
    res, rec = simulate(
        loop_system(tmp_path, gain_fmu, 'algebraic_loops = "iterate"\nloop_tolerance = 1e-14\n'), fmu_dir
    )
    assert res.status == "ok"
    y1 = (b1 + k1 * b2) / (1 - k1 * k2)
    y2 = k2 * y1 + b2
    assert abs(rec["g1"]["y"] - y1).max() < 1e-12 and abs(rec["g2"]["y"] - y2).max() < 1e-12


def test_divergent_algebraic_loop_stops_with_a_message(tmp_path, gain_fmu, fmu_dir):
    # |k1 k2| > 1: the fixed-point iteration cannot converge
    res, _ = simulate(
        loop_system(tmp_path, gain_fmu, 'algebraic_loops = "iterate"\nloop_max_iterations = 30\n', k1=2.0, k2=-1.5),
        fmu_dir,
    )
    assert res.status == "diverged" and ("did not converge" in res.message or "not finite" in res.message)


def test_string_connection(tmp_path, gain_fmu, fmu_dir):
    """g1.tagged (String output) -> g2.tag (String input), next to a Real link; no loop."""
    from amb_cosim.orchestrator.amb.runtime.extensions import amb_extensions
    from amb_cosim.orchestrator.engine.config.runfile import read_run
    from amb_cosim.orchestrator.engine.run import load

    sim = load(read_run(loop_system(tmp_path, gain_fmu, "", closed=False)), extensions=amb_extensions())
    try:
        assert sim.run([]).status == "ok"
        assert sim.system.instances["g2"].get_value("tagged") == "a!!"
        assert sim.system.instances["g2"].get_value("y") == -0.8 * (0.5 * 0.0 + 1.0) + 2.0
    finally:
        sim.system.close()
