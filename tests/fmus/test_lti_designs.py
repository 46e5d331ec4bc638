"""Controller designs in machine data as state-space (``ss``) or transfer-function (``tf``)
entries: they run in our controller FMU and flow into the loop analysis like our factor designs.
Checked against the same controller given as factors (Eq 34, Eq 18)."""

import json
import shutil
import tomllib

import numpy as np
import pytest
import tomli_w

from amb_cosim import models
from amb_cosim.components.actuator import ActuatorParams
from amb_cosim.components.analysis.loop import LinearLoop
from amb_cosim.components.analysis.margins import gain_range
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.controllers.siso import factor_tf
from amb_cosim.components.rotor import RotorModel

from conftest import LANTTO, cli, hammer_toml

DESIGNS = models.machine(LANTTO).load("controllers")


def as_ss(name: str) -> dict:
    A, B, C, D = ControllerDesign.from_dict(name, DESIGNS[name]).continuous()
    return {"structure": "ss", "A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist()}


def test_an_ss_design_is_the_same_loop():
    rotor = RotorModel.from_dict(models.machine(LANTTO).load("rotor"))
    act = ActuatorParams.from_dict(models.machine(LANTTO).load("actuator"))
    ours = LinearLoop(rotor, act, ControllerDesign.from_dict("eq34", DESIGNS["eq34"]))
    ss = LinearLoop(rotor, act, ControllerDesign.from_dict("eq34_ss", as_ss("eq34")))
    w = np.logspace(1, 4, 50)
    np.testing.assert_allclose(ss.controller.frequency_response(w), ours.controller.frequency_response(w), rtol=1e-9)
    assert gain_range(ss, 0.0) == pytest.approx(gain_range(ours, 0.0), rel=1e-9)
    np.testing.assert_allclose(np.sort_complex(ss.poles(0.0)), np.sort_complex(ours.poles(0.0)), rtol=1e-9)


def test_a_tf_design_equals_its_factors():
    """Eq 18 as one polynomial pair in every channel (its factors multiplied out)."""
    factors = ControllerDesign.from_dict("eq18", DESIGNS["eq18"])
    num, den = np.array([1.0]), np.array([1.0])
    for f in factors.blocks[0]:
        n, d = factor_tf(f)
        num, den = np.polymul(num, n), np.polymul(den, d)
    tf = ControllerDesign.from_dict("eq18_tf", {"structure": "tf", "num": num.tolist(), "den": den.tolist()})
    w = np.logspace(1, 4, 50)
    np.testing.assert_allclose(tf.frequency_response(w), factors.frequency_response(w), rtol=1e-8)
    A, B, C, D = tf.continuous()
    assert A.shape == (16, 16) and np.allclose(D, np.diag(np.diag(D)))


def test_bad_designs_are_refused():
    with pytest.raises(ValueError, match="an ss design needs A, B, C, D"):
        ControllerDesign.from_dict("x", {"structure": "ss", "A": [[0.0]]})
    with pytest.raises(ValueError, match="D must be 4x4"):
        ControllerDesign.from_dict("x", {"structure": "ss", "A": [], "B": [], "C": [], "D": [[1.0]]})
    with pytest.raises(ValueError, match="unknown structure 'zpk'"):
        ControllerDesign.from_dict("x", {"structure": "zpk"})


@pytest.mark.slow
def test_an_ss_design_in_machine_data_runs_and_is_analysed_like_its_factors(tmp_path, fmu_dir):
    """A copy of the Lantto machine whose controller is Eq 34 given as matrices: the same hammer
    response as the shipped machine (our FMUs built for it), and the same analysis."""
    mach = tmp_path / "lantto_ss"
    shutil.copytree(LANTTO, mach, ignore=shutil.ignore_patterns("*.mcap"))
    ctl = tomllib.loads((mach / "controllers.toml").read_text())
    ctl["eq34_ss"] = as_ss("eq34")
    (mach / "controllers.toml").write_text(tomli_w.dumps(ctl))
    (mach / "machine.toml").write_text(
        (mach / "machine.toml").read_text().replace('design = "eq34"', 'design = "eq34_ss"')
    )
    ssd = (mach / "system.ssd").read_text()
    assert '<ssv:String value="eq34"/>' in ssd  # the system binds the design by name
    (mach / "system.ssd").write_text(ssd.replace('<ssv:String value="eq34"/>', '<ssv:String value="eq34_ss"/>'))
    out = {}
    for name, folder in (("shipped", LANTTO), ("ss", mach)):
        run = tmp_path / f"{name}.toml"
        run.write_text(hammer_toml(folder / "system.ssd", stop=0.03))
        assert cli("run", str(run), "-o", str(tmp_path / f"{name}.mcap"), "-q").returncode == 0
        r = cli(
            "analyze",
            str(run),
            "--speeds",
            "0",
            "-o",
            str(tmp_path / f"an_{name}"),
            "--json",
            str(tmp_path / f"{name}.json"),
        )
        assert r.returncode == 0, r.stderr
        out[name] = json.loads((tmp_path / f"{name}.json").read_text())
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    a, b = read_signals(tmp_path / "shipped.mcap")["/rotor"], read_signals(tmp_path / "ss.mcap")["/rotor"]
    peak = np.max(np.abs(a["y_1x"]))
    for k in ("y_1x", "y_2x", "y_1y", "y_2y"):
        assert np.max(np.abs(a[k] - b[k])) <= 1e-9 * peak, k
    assert out["ss"]["speeds"]["0"]["gain_range"] == pytest.approx(
        out["shipped"]["speeds"]["0"]["gain_range"], rel=1e-6
    )
    assert out["ss"]["description"]["controller"] == "eq34_ss"
