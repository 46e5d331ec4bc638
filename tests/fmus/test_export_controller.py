"""export_controller: any python-control design -> FMU -> our orchestrator, against python-control's
own simulation of the discretized system (``forced_response``); the Lantto Eq 34 controller
re-exported from its python-control object against our AmbController in the hammer; the CLI on
.npz, .toml and .py designs."""

from __future__ import annotations

import textwrap

import control
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from amb_cosim import models
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.fmus.packaging.export_controller import export_controller, read_design

from conftest import LANTTO, cli, hammer_toml, simulate
from systems import inside

STEP = 1e-3
N = 400


def drive(tmp_path, fmu, m: int, rng, gain: float = 1.0):
    """Run ``fmu`` alone for N steps, each input stepped at its own time to its own level; returns
    (input sequence U (m x N+1), recorded outputs (p x N+1))."""
    times = rng.integers(0, N // 2, size=m) * STEP
    levels = rng.normal(size=m)
    (tmp_path / "c.ssd").write_text(
        '<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        f'version="1.0" name="c"><ssd:System name="c"><ssd:Elements><ssd:Component name="ctrl" source="{inside(fmu, tmp_path, "ctrl").as_posix()}"/>'
        "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>"
    )
    events = "".join(
        f'[[events]]\nkind = "step"\ntarget = "ctrl.u_{j + 1}"\ntime = {float(times[j])!r}\nvalue = {float(levels[j])!r}\n'
        for j in range(m)
    )
    (tmp_path / "c.toml").write_text(
        f'system = "c.ssd"\nstop_time = {N * STEP!r}\nstep = {STEP!r}\n[parameters.ctrl]\ngain = {gain!r}\n' + events
    )
    res, rec = simulate(tmp_path / "c.toml")
    assert res.status == "ok", res.message
    t = np.arange(N + 1) * STEP
    U = np.array([np.where(t >= times[j] - 1e-3 * STEP, levels[j], 0.0) for j in range(m)])
    p = len([k for k in rec["ctrl"] if k.startswith("y_")])
    return U, np.array([rec["ctrl"][f"y_{i + 1}"] for i in range(p)])


@pytest.mark.parametrize(
    "kind,n,p,m,method",
    [
        ("discrete", 1, 1, 1, None),
        ("discrete", 4, 2, 3, None),
        ("discrete", 8, 4, 4, None),
        ("continuous", 3, 2, 2, "tustin"),
        ("continuous", 6, 3, 2, "zoh"),
        ("continuous", 5, 1, 3, "foh"),
    ],
)
def test_random_designs_equal_forced_response(tmp_path, kind, n, p, m, method):
    rng = np.random.default_rng(n * 100 + p * 10 + m)
    np.random.seed(n * 100 + p * 10 + m)  # control.drss/rss draw from numpy's global state
    if kind == "discrete":
        sys = control.drss(n, p, m, dt=STEP)
        fmu = export_controller(sys, tmp_path / "Ctrl.fmu")
        dsys = sys
    else:
        sys = control.rss(n, p, m) * 20.0  # poles within reach of a 1 ms step
        fmu = export_controller(sys, tmp_path / "Ctrl.fmu", Ts=STEP, method=method)
        dsys = control.sample_system(sys, STEP, method=method)
    assert validate_fmu(str(fmu)) == []
    U, Y = drive(tmp_path, fmu, m, rng, gain=0.7)
    ref = control.forced_response(dsys, np.arange(N + 1) * STEP, U).outputs.reshape(p, N + 1) * 0.7
    scale = max(np.max(np.abs(ref)), 1e-300)
    assert np.max(np.abs(Y - ref)) <= 1e-12 * scale, np.max(np.abs(Y - ref)) / scale
    assert np.max(np.abs(ref)) > 1e-6  # the design was excited


def test_the_eq34_controller_reexported_gives_the_hammer_bit_for_bit(tmp_path, fmu_dir):
    """Our AmbController (Eq 34, tustin at 10 us) against the same design exported from its
    python-control object (-C, -D: our FMU's output is -gain (C x + D y)), swapped into the hammer
    (no gravity, both at rest)."""
    mach = models.machine(LANTTO)
    name, Ts = mach.settings["controller"]["design"], mach.settings["controller"]["sample_period"]
    design = ControllerDesign.from_dict(name, mach.load("controllers")[name])
    channels = ("1x", "2x", "1y", "2y")
    fmu = export_controller(
        -design.to_control(),
        tmp_path / "Eq34.fmu",
        Ts=Ts,
        method="tustin",
        inputs=[f"y_{c}" for c in channels],
        outputs=[f"i_ref_{c}" for c in channels],
        input_unit="m",
        output_unit="A",
    )
    text = hammer_toml(start="rest", linear=True) + "[parameters.rotor]\ng = 0.0\n"
    (tmp_path / "ours.toml").write_text(text)
    (tmp_path / "exported.toml").write_text(text)
    _, ours = simulate(tmp_path / "ours.toml", fmu_dir)
    _, exported = simulate(tmp_path / "exported.toml", fmu_dir, swap={"controller": fmu})
    for c in channels:
        a, b = ours["rotor"][f"y_{c}"], exported["rotor"][f"y_{c}"]
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(ours["rotor"]["y_1x"])), c
    assert np.max(np.abs(ours["rotor"]["y_1x"])) > 1e-5  # the hammer moved the rotor


@pytest.mark.slow
def test_design_files_through_the_cli(tmp_path):
    A, B, C, D = (
        np.array([[0.9, 0.1], [0.0, 0.8]]),
        np.array([[1.0], [0.5]]),
        np.array([[1.0, -1.0]]),
        np.array([[0.2]]),
    )
    np.savez(tmp_path / "d.npz", A=A, B=B, C=C, D=D, dt=STEP)
    (tmp_path / "d.toml").write_text("[tf]\nnum = [2.0, 1.0]\nden = [1.0, 30.0, 200.0]\n")
    (tmp_path / "d.py").write_text(
        textwrap.dedent("""
        import control

        def design():
            return control.tf([10.0, 1.0], [0.01, 1.0])
    """)
    )
    for design, extra in (
        ("d.npz", []),
        ("d.toml", ["--Ts", "1e-4", "--method", "zoh"]),
        (
            "d.py",
            [
                "--Ts",
                "1e-4",
                "--inputs",
                "y_1x",
                "--outputs",
                "i_ref_1x",
                "--input-unit",
                "m",
                "--output-unit",
                "A",
                "--fmi",
                "3",
            ],
        ),
    ):
        out = tmp_path / f"{design.replace('.', '_')}.fmu"
        r = cli("export-controller", str(tmp_path / design), "-o", str(out), *extra)
        assert r.returncode == 0, r.stderr
        assert validate_fmu(str(out)) == [] and "wrote" in r.stdout
    assert read_design(tmp_path / "d.npz").dt == STEP
    (tmp_path / "sf.toml").write_text("[state_feedback]\nK = [[1.0, 2.0]]\nKi = [[0.5]]\n")
    sf = read_design(tmp_path / "sf.toml")  # inputs [x (2), y (1), r (1)], one integrator
    assert (sf.nstates, sf.ninputs, sf.noutputs) == (1, 4, 1)
    np.testing.assert_array_equal(sf.D, [[-1.0, -2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(sf.C, [[-0.5]])
    r = cli("export-controller", str(tmp_path / "d.toml"), "-o", str(tmp_path / "x.fmu"))
    assert r.returncode == 2 and "needs a positive sample period Ts" in r.stderr, r.stderr
    r = cli("export-controller", str(tmp_path / "d.npz"), "-o", str(tmp_path / "y.fmu"), "--input-unit", "furlong")
    assert r.returncode == 2 and "unit 'furlong' is not one we define" in r.stderr, r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("master", ["ecos", "libcosim"])
def test_an_exported_controller_runs_in_other_masters(tmp_path, master):
    """The same FMU in ecos and libcosim (through our exported .ssp): they read the outputs after
    each step, y = gain (C x[k+1] + D u[k]) with the input u[k] held over step k."""
    from amb_cosim.orchestrator.engine.export_ssp import export_ssp

    from other_masters import run_ecos, run_libcosim

    np.random.seed(5)
    sys = control.drss(4, 2, 2, dt=STEP)
    fmu = export_controller(sys, tmp_path / "Ctrl.fmu")
    (tmp_path / "c.ssd").write_text(
        '<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        f'version="1.0" name="c"><ssd:System name="c"><ssd:Elements><ssd:Component name="ctrl" source="{inside(fmu, tmp_path, "ctrl").as_posix()}"/>'
        "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>"
    )
    (tmp_path / "c.toml").write_text(f'system = "c.ssd"\nstop_time = {N * STEP!r}\nstep = {STEP!r}\n')
    export_ssp(tmp_path / "c.toml", tmp_path / "c.ssp")
    t_on, dur, amp = 0.05, 0.02, 1.5
    out = (run_ecos if master == "ecos" else run_libcosim)(
        tmp_path / "c.ssp", STEP, N, [("ctrl", "y_1"), ("ctrl", "y_2")], pulse=("ctrl", "u_1", t_on, dur, amp)
    )
    k = np.arange(N + 1)
    U = np.vstack([np.where((k >= round(t_on / STEP)) & (k < round((t_on + dur) / STEP)), amp, 0.0), np.zeros(N + 1)])
    r = control.forced_response(sys, k * STEP, U, return_x=True)
    X = r.states
    D, C = np.asarray(sys.D), np.asarray(sys.C)
    ref = C @ X[:, 1:] + D @ U[:, :-1]  # after step k: state k+1, input of step k
    got = np.vstack([out[("ctrl", "y_1")], out[("ctrl", "y_2")]])
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref)) and np.max(np.abs(ref)) > 1e-3


def test_a_mimo_transfer_function_is_realized_without_slycot():
    from amb_cosim.fmus.packaging.export_controller import tf_to_ss

    G = control.tf(
        [[[1.0, 2.0], [3.0]], [[1.0], [1.0, 0.5]]], [[[1.0, 3.0, 2.0], [1.0, 4.0]], [[1.0, 1.0], [2.0, 1.0, 1.0]]]
    )
    S = tf_to_ss(G)
    w = np.logspace(-2, 2, 9)
    err = np.abs(G.frequency_response(w).complex - S.frequency_response(w).complex)
    assert S.A.shape == (6, 6) and np.max(err) < 1e-12


def test_a_static_state_feedback_exports(tmp_path):
    from amb_cosim.fmus.packaging.export_controller import state_feedback

    K = np.array([[1.0, -2.0, 0.5], [0.0, 3.0, -1.0]])
    fmu = export_controller(state_feedback(K), tmp_path / "Sf.fmu", Ts=STEP)
    assert validate_fmu(str(fmu)) == []
    U, Y = drive(tmp_path, fmu, 3, np.random.default_rng(3))
    np.testing.assert_allclose(Y, -K @ U, rtol=1e-15, atol=0)


@pytest.mark.slow
def test_the_mbc500_servo_exported_with_integral_action_equals_its_machine_fmu(tmp_path, fmu_cache):
    """u = -K x - Ki int(r - y) with K = -F, Ki = -G of models/mbc500/servo.toml, exported and
    swapped in for the AmbServoController the machine builds: the same levitation."""
    from amb_cosim.fmus.packaging.export_controller import state_feedback
    from amb_cosim.orchestrator.engine.readback.readback import read_signals

    mbc = models.DATA / "mbc500"
    servo = models.machine(mbc).load("servo")
    axes = ("l1", "r1", "l3", "r3")
    names = [f"{v}_{a}" for v in ("g", "gdot", "i", "y", "r") for a in axes]
    units = ["m"] * 4 + ["m/s"] * 4 + ["A"] * 4 + ["m"] * 8
    fmu = export_controller(
        state_feedback(-np.array(servo["F"]), -np.array(servo["G"])),
        tmp_path / "Servo.fmu",
        Ts=servo["Ts"],
        method=servo["method"],
        inputs=names,
        outputs=[f"e_{a}" for a in axes],
        input_unit=units,
        output_unit="V",
    )
    runs = {}
    for name, extra in (("machine", []), ("exported", ["--swap", f"servo={fmu}"])):
        out = tmp_path / f"{name}.mcap"
        r = cli("run", str(mbc / "levitation.toml"), "-o", str(out), "-q", *extra)
        assert r.returncode == 0, r.stderr
        runs[name] = read_signals(out)["/plant"]
    for a in axes:
        assert np.max(np.abs(runs["machine"][f"g_{a}"] - runs["exported"][f"g_{a}"])) <= 1e-12 * 2.5e-4


@pytest.mark.slow
def test_analyze_takes_an_exported_controller(tmp_path, fmu_dir):
    """`analyze --swap controller=Eq34.fmu` (Eq 34 exported from its python-control object) gives
    the analysis of our own Eq 34 controller: the loop analysis accepts any LTI controller."""
    import json

    mach = models.machine(LANTTO)
    name, Ts = mach.settings["controller"]["design"], mach.settings["controller"]["sample_period"]
    design = ControllerDesign.from_dict(name, mach.load("controllers")[name])
    # ports in another order than ours: the analysis maps them by name
    fmu = export_controller(
        -design.to_control()[[1, 0, 2, 3], [3, 2, 1, 0]],
        tmp_path / "Eq34.fmu",
        Ts=Ts,
        inputs=[f"y_{c}" for c in ("2y", "1y", "2x", "1x")],
        outputs=[f"i_ref_{c}" for c in ("2x", "1x", "1y", "2y")],
        input_unit="m",
        output_unit="A",
    )
    res = {}
    for label, extra in (("ours", []), ("exported", ["--swap", f"controller={fmu}"])):
        js = tmp_path / f"{label}.json"
        r = cli(
            "analyze",
            str(LANTTO / "hammer.toml"),
            "--speeds",
            "0,540",
            "-o",
            str(tmp_path / label),
            "--json",
            str(js),
            *extra,
        )
        assert r.returncode == 0, r.stderr
        res[label] = json.loads(js.read_text())
    assert res["exported"]["description"]["controller"] == "Eq34"
    for k in ("0", "540"):
        a, b = res["ours"]["speeds"][k], res["exported"]["speeds"][k]
        assert b["stable"] and b["gain_range"] == pytest.approx(a["gain_range"], rel=1e-6)
        assert b["sensitivity"]["output"]["peak"] == pytest.approx(a["sensitivity"]["output"]["peak"], rel=1e-6)
    r = cli("analyze", str(LANTTO / "hammer.toml"), "--swap", f"controller={tmp_path / 'Ctrl.fmu'}")
    assert r.returncode == 2
