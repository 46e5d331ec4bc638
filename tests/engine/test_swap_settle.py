"""Swap is a promise: the shipped hammer with our rotor replaced by an independent rotor FMU,
and the generic ``start = "settle"`` against the exact levitated start.

``IndepRotor`` is written here, not from our components: the Appendix C numbers are typed into
its source at build time (it has no parameters at all), the second-order model of Eq 8 is
assembled here, discretized with scipy's ``cont2discrete`` (ZOH) and stepped with numpy. It has
our rotor's port contract (F_*, Fd_*, Omega -> y_*, p_*, v_*, beta) and declares no direct
feedthrough, as a third-party rotor would.
"""

import textwrap
import tomllib
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from amb_cosim.orchestrator.engine.readback.readback import read_events, read_signals

from conftest import LANTTO, build_python_fmu, cli

CH = ("1x", "2x", "1y", "2y")

ROTOR = textwrap.dedent('''
    import numpy as np
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real
    from scipy.signal import cont2discrete

    M, K, D, G = {M}, {K}, {D}, {G}
    BB, CS = {B_b}, {C_S}
    CH = ("1x", "2x", "1y", "2y")
    _PINS = []


    class IndepRotor(Fmi2Slave):
        """Eq 8 of Lantto (1999) at the speed of the first step, no gravity, no unbalance."""

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            _PINS.append(globals())        # pythonfmu 0.7 loader work-around
            self.u = {{}}
            for c in CH:
                for k in ("F_", "Fd_"):
                    self.u[k + c] = 0.0
                    self.register_variable(Real(k + c, causality=Fmi2Causality.input,
                                                getter=lambda n=k + c: self.u[n], setter=lambda v, n=k + c: self.u.__setitem__(n, v)))
            self.Omega = 0.0
            self.register_variable(Real("Omega", causality=Fmi2Causality.input))
            self.out = {{}}
            for k in ("y_", "p_", "v_"):
                for c in CH:
                    self.out[k + c] = 0.0
                    self.register_variable(Real(k + c, causality=Fmi2Causality.output, getter=lambda n=k + c: self.out[n]))
            self.beta = 0.0
            self.register_variable(Real("beta", causality=Fmi2Causality.output))
            n = len(M)
            self.x = np.zeros(4 * n)
            self.h = None

        def _discretize(self, h):
            n = len(M)
            Mi, Kd, Dd, Gm = np.diag(1 / np.array(M)), np.diag(K), np.diag(D), np.array(G)
            W, Z = self.Omega, np.zeros((n, n))
            # q = [qX, qY]: M q'' + [[D, W G], [-W G, D]] q' + [[K, W D], [-W D, K]] q = [B F_X; B F_Y]
            Ct = np.block([[Dd, W * Gm], [-W * Gm, Dd]])
            Kt = np.block([[Kd, W * Dd], [-W * Dd, Kd]])
            Minv = np.block([[Mi, Z], [Z, Mi]])
            B = np.array(BB)
            Bt = np.block([[B, np.zeros((n, 2))], [np.zeros((n, 2)), B]])
            A = np.block([[np.zeros((2 * n, 2 * n)), np.eye(2 * n)], [-Minv @ Kt, -Minv @ Ct]])
            Bc = np.vstack([np.zeros((2 * n, 4)), Minv @ Bt])
            self.Ad, self.Bd, *_ = cont2discrete((A, Bc, np.eye(4 * n), np.zeros((4 * n, 4))), h, method="zoh")
            self.h = h

        def do_step(self, t, h):
            if self.h != h:
                self._discretize(h)
            f = np.array([self.u["F_" + c] + self.u["Fd_" + c] for c in CH])
            self.x = self.Ad @ self.x + self.Bd @ f
            self.beta += self.Omega * h
            n = len(M)
            qX, qY, vX, vY = self.x[:n], self.x[n:2 * n], self.x[2 * n:3 * n], self.x[3 * n:]
            cs, bt = np.array(CS), np.array(BB).T
            y = list(cs @ qX) + list(cs @ qY)
            p = list(bt @ qX) + list(bt @ qY)
            v = list(bt @ vX) + list(bt @ vY)
            for k, vals in (("y_", y), ("p_", p), ("v_", v)):     # 1x, 2x from plane X; 1y, 2y from Y
                for i, c in enumerate(CH):
                    self.out[k + c] = float(vals[i])
            return True


    _GLOBALS_PIN = globals()
''')


def _no_feedthrough(fmu):
    """Declare that no output depends directly on an input (pythonfmu 0.7 leaves it unsaid)."""
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                for u in root.find("ModelStructure").iter("Unknown"):
                    u.set("dependencies", "")
                data = ET.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(item, data)
    tmp.replace(fmu)


@pytest.fixture(scope="module")
def indep_rotor(tmp_path_factory):
    with open(LANTTO / "rotor.toml", "rb") as f:
        r = tomllib.load(f)
    fmu = build_python_fmu(
        ROTOR.format(**{k: repr(r[k]) for k in ("M", "K", "D", "G", "B_b", "C_S")}),
        "amb_test_indep_rotor",
        tmp_path_factory.mktemp("indep"),
        "IndepRotor",
    )
    _no_feedthrough(fmu)
    return fmu


@pytest.mark.slow
def test_swapped_rotor_gives_the_same_hammer_response(tmp_path, fmu_dir, indep_rotor):
    """Shipped hammer (nonlinear actuator, Eq 34): our rotor with gravity off versus the
    independent rotor (no gravity) swapped in by --swap, started by settling."""
    ours = tmp_path / "ours.toml"
    text = (
        (LANTTO / "hammer.toml")
        .read_text()
        .replace('system = "system.ssd"', f'system = "{(LANTTO / "system.ssd").as_posix()}"')
    )
    ours.write_text(text + "\n[parameters.rotor]\ng = 0.0\n")
    a, b = tmp_path / "ours.mcap", tmp_path / "swapped.mcap"
    r1 = cli("run", str(ours), "-o", str(a), "-q")
    assert r1.returncode == 0, r1.stderr
    r2 = cli(
        "run", str(LANTTO / "hammer.toml"), "-o", str(b), "-q", "--swap", f"rotor={indep_rotor}", "--start", "settle"
    )
    assert r2.returncode == 0, r2.stderr
    # the bindings the independent rotor does not have are dropped, named in one warning line
    warn = [l for l in r2.stderr.splitlines() if "warning" in l]
    assert len(warn) == 1 and "rotor.g" in warn[0] and "rotor.gravity_angle" in warn[0], r2.stderr
    assert any("dropped" in e["message"] for e in read_events(b))
    sa, sb = read_signals(a, ["/rotor"])["/rotor"], read_signals(b, ["/rotor"])["/rotor"]
    assert np.array_equal(sa["t"], sb["t"])
    peak = max(np.max(np.abs(sa[f"y_{c}"])) for c in CH)
    assert peak > 50e-6  # the hammer did move the rotor
    for c in CH:
        assert np.max(np.abs(sa[f"y_{c}"] - sb[f"y_{c}"])) < 0.01 * peak, c


def test_strict_swap_refuses_missing_bindings(tmp_path, fmu_dir, indep_rotor):
    r = cli(
        "run",
        str(LANTTO / "hammer.toml"),
        "-o",
        str(tmp_path / "x.mcap"),
        "--swap",
        f"rotor={indep_rotor}",
        "--start",
        "settle",
        "--strict",
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "component 'rotor' (IndepRotor.fmu) has no variable 'g'" in r.stderr, r.stderr


def test_levitated_start_refuses_a_foreign_rotor_and_points_to_settle(tmp_path, fmu_dir, indep_rotor):
    r = cli("run", str(LANTTO / "hammer.toml"), "-o", str(tmp_path / "x.mcap"), "--swap", f"rotor={indep_rotor}")
    assert r.returncode == 2 and "settle" in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.slow
def test_settle_start_equals_the_levitated_start(tmp_path, fmu_dir):
    """Shipped hammer under gravity: settled from rest (events held off) versus the exact
    levitated equilibrium; the response after the start agrees within 1 % of the peak. (Both with
    the native FMUs: the settling is the engine's, whatever FMUs it steps.)"""
    a, b = tmp_path / "lev.mcap", tmp_path / "settle.mcap"
    assert cli("run", str(LANTTO / "hammer.toml"), "-o", str(a), "-q", "--native").returncode == 0
    r = cli("run", str(LANTTO / "hammer.toml"), "-o", str(b), "-q", "--start", "settle", "--native")
    assert r.returncode == 0, r.stderr
    assert "settled" in r.stdout
    sa, sb = read_signals(a, ["/rotor"])["/rotor"], read_signals(b, ["/rotor"])["/rotor"]
    peak = max(np.max(np.abs(sa[f"y_{c}"])) for c in CH)
    assert peak > 50e-6
    for c in CH:
        assert np.max(np.abs(sa[f"y_{c}"] - sb[f"y_{c}"])) < 0.01 * peak, c


def test_settle_time_limit_is_a_clear_error(tmp_path, fmu_dir):
    run = tmp_path / "s.toml"
    run.write_text(
        (LANTTO / "hammer.toml")
        .read_text()
        .replace('system = "system.ssd"', f'system = "{(LANTTO / "system.ssd").as_posix()}"')
        .replace('start = "levitated"', 'start = "settle"')
        + '\n[settle]\noutputs = ["rotor.y_1y"]\ntolerance = 1e-12\nwindow = 0.01\ntime_limit = 0.02\n'
    )
    r = cli("run", str(run), "-o", str(tmp_path / "s.mcap"))
    assert r.returncode == 2 and "not settled within time_limit" in r.stderr and "rotor.y_1y" in r.stderr, r.stderr
