"""The engine's run summary holds what any system has: outputs named like AMB ports (``y_*``,
``sat_*``) get no figures from the engine; the AMB layer's statistics observer adds them."""

import textwrap

import pytest

from amb_cosim.orchestrator.amb.runtime.amb_stats import AmbStats, format_figures, recorded_figures
from amb_cosim.orchestrator.engine.config.runfile import read_run
from amb_cosim.orchestrator.engine.observe.summary import format_summary
from amb_cosim.orchestrator.engine.readback.readback import info
from amb_cosim.orchestrator.engine.run import Extensions, run_config

from conftest import build_python_fmu
from systems import small_system

# y_1x ramps down from 0 at -2 per second; sat_1x is set once t >= 0.05 s
PORTS = textwrap.dedent("""
    from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Real

    _PINS = []


    class Ports(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            _PINS.append(globals())
            self.t = 0.0
            self.register_variable(Real("y_1x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                        getter=lambda: -2.0 * self.t))
            self.register_variable(Real("sat_1x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                        getter=lambda: 1.0 if self.t >= 0.05 - 1e-12 else 0.0))

        def do_step(self, t, h):
            self.t = t + h
            return True


    _GLOBALS_PIN = globals()
""")


@pytest.fixture(scope="module")
def ports_system(tmp_path_factory):
    d = tmp_path_factory.mktemp("ports")
    fmu = build_python_fmu(PORTS, "amb_test_ports", d, "Ports")
    ssd = small_system(d, "ports", {"plant": fmu})
    run = d / "run.toml"
    run.write_text(f'system = "{ssd.as_posix()}"\nstop_time = 0.1\nstep = 0.01\n')
    return run


def test_the_engine_summary_has_no_amb_figures(ports_system, tmp_path):
    summary, out = run_config(read_run(ports_system), tmp_path / "plain.mcap", warn=None)
    assert summary["status"] == "ok" and summary["steps"] == 10
    assert "peak" not in summary and "sat_time" not in summary
    text = format_summary(summary)
    assert "peak" not in text and "saturation" not in text
    d = info(out)
    assert "peak" not in d and "sat_time" not in d


def test_the_amb_statistics_add_them(ports_system, tmp_path):
    summary, out = run_config(
        read_run(ports_system), tmp_path / "amb.mcap", warn=None, extensions=Extensions(observers=lambda: [AmbStats()])
    )
    # logged at t = 0 .. 0.1 s: |y| peaks at 2 x 0.1 = 0.2 m; sat set at 0.05 .. 0.1 s: 6 samples of 10 ms
    assert summary["peak"] == {"plant.y_1x": pytest.approx(0.2, rel=1e-12)}
    assert summary["sat_time"] == {"plant.sat_1x": pytest.approx(0.06, rel=1e-12)}
    rec = recorded_figures(out, info(out))  # from the file: the same figures
    assert rec["peak"] == summary["peak"]
    assert rec["sat_time"] == {"plant.sat_1x": pytest.approx(summary["sat_time"]["plant.sat_1x"], rel=1e-12)}
    lines = format_figures(summary)
    assert lines[0] == "peak displacement" and "200000.00 um" in lines[1]
    assert lines[2] == "time in saturation" and "60.000 ms" in lines[3]
