"""Rotor FEM (issue "Rotor FEM"): Timoshenko elements against beam theory, the rigid-body
properties exactly, the gyroscopic split against a hand-derived overhung disk, the modal reduction
against the full FEM, and the CLI from a shaft file to a machine that builds, runs and is analysed.

References (independent of the code under test):

* Euler-Bernoulli free-free beam: w_n = (beta_n L)^2 sqrt(E I / (rho A L^4)), beta L = 4.7300,
  7.8532, 10.9956;
* Timoshenko beam theory, solved exactly: kappa G A (w'' - psi') + rho A w^2 w = 0,
  E I psi'' + kappa G A (w' - psi) + rho I w^2 psi = 0, free ends E I psi' = 0 and
  kappa G A (w' - psi) = 0; the 4 x 4 transfer matrix expm(A L) of [w, w', psi, psi'] from end to
  end, its 2 x 2 boundary determinant's roots in w (shear and rotary inertia lower the frequencies);
* Green-Stodola overhung disk: a disk (m, I_d, I_p) at the tip of a massless cantilever whose tip
  stiffness is the inverse of the flexibility [[L^3/3EI + L/(kappa G A), L^2/2EI], [L^2/2EI, L/EI]];
  whirl r = R e^(j w t): det [[k11 - m w^2, k12], [k12, k22 - I_d w^2 + I_p Omega w]] = 0.
"""

import csv
import json
import tomllib

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from amb_cosim.components.fem.model import HZ, RotorFem
from amb_cosim.components.fem.shaft import shaft_from_dict
from amb_cosim.components.rotor import RotorModel
from amb_cosim.models import DATA, SHIPPED

from conftest import cli

STEEL = {"E": 2.11e11, "nu": 0.3, "rho": 7810.0}
COMPRESSOR = DATA / "shafts" / "compressor.toml"
ENDS = [{"kind": k, "name": n, "node": 0} for k in ("bearing", "sensor") for n in ("1", "2")]


def uniform(L: float, d: float, n: int) -> RotorFem:
    stations = [dict(s, node=0 if s["name"] == "1" else n) for s in ENDS]
    return RotorFem.assemble(
        shaft_from_dict(
            {"material": STEEL, "section": [{"length": L, "outer_diameter": d, "n": n}], "station": stations}
        )
    )


def euler_bernoulli(L: float, d: float) -> np.ndarray:
    A, I = np.pi * d * d / 4, np.pi * d**4 / 64
    return np.array([4.7300408, 7.8532046, 10.9956078]) ** 2 / HZ * np.sqrt(STEEL["E"] * I / (STEEL["rho"] * A * L**4))


def timoshenko(L: float, d: float, count: int = 3) -> np.ndarray:
    """The exact free-free frequencies [Hz] of a solid Timoshenko beam (module docstring)."""
    E, rho, nu = STEEL["E"], STEEL["rho"], STEEL["nu"]
    G, A, I = E / (2 * (1 + nu)), np.pi * d * d / 4, np.pi * d**4 / 64
    kGA = 6 * (1 + nu) / (7 + 6 * nu) * G * A

    def det(w):
        S = np.array(
            [
                [0, 1, 0, 0],
                [-rho * A * w * w / kGA, 0, 0, 1],
                [0, 0, 0, 1],
                [0, -kGA / (E * I), kGA / (E * I) - rho * I * w * w / (E * I), 0],
            ]
        )
        T = expm(S * L)
        a, b = T @ [1.0, 0, 0, 0], T @ [0, 1.0, 1.0, 0]  # w(0) = 1; psi(0) = w'(0) = 1 (no shear)
        return np.linalg.det([[a[3], b[3]], [a[1] - a[2], b[1] - b[2]]])

    ws = np.linspace(1.0, 1.2 * HZ * euler_bernoulli(L, d)[count - 1], 1200)
    v = [det(w) for w in ws]
    roots = [
        brentq(det, ws[k], ws[k + 1], xtol=1e-12) for k in range(len(ws) - 1) if np.sign(v[k]) != np.sign(v[k + 1])
    ]
    return np.array(roots[:count]) / HZ


def test_slender_shaft_against_euler_bernoulli():
    """L/d = 200: the first three bending frequencies within 0.1 % of beta L = 4.7300, 7.8532,
    10.9956 (20 elements), the error falling with the element count."""
    L, d = 1.0, 0.005
    eb = euler_bernoulli(L, d)
    errs = []
    for n in (5, 10, 20):
        f, _ = uniform(L, d, n).bending_modes(3)
        errs.append(np.abs(f / eb - 1))
    assert np.all(errs[-1] < 1e-3), errs[-1]
    assert np.all(errs[0] > errs[1]) and errs[0][2] > 10 * errs[-1][2]


def test_thick_shaft_against_timoshenko_theory():
    """L/d = 5: the FEM converges on the exact Timoshenko frequencies (0.01 %, 0.05 %, 0.15 % at 40
    elements, the error quartering with each halving of the elements), 9-30 % below Euler-Bernoulli."""
    L, d = 0.5, 0.1
    exact, eb = timoshenko(L, d), euler_bernoulli(L, d)
    assert np.all(exact < 0.92 * eb) and exact[2] < 0.72 * eb[2]  # shear and rotary inertia lower them
    errs = [uniform(L, d, n).bending_modes(3)[0] / exact - 1 for n in (10, 20, 40)]
    assert np.all(errs[-1] > 0) and np.all(errs[-1] < [2e-4, 6e-4, 1.5e-3]), errs[-1]  # consistent mass: from above
    for coarse, fine in zip(errs, errs[1:]):
        assert np.all((coarse / fine > 3.5) & (coarse / fine < 4.5)), coarse / fine


def stepped() -> dict:
    return {
        "material": STEEL,
        "section": [
            {"length": 0.12, "outer_diameter": 0.06, "n": 3},
            {
                "length": 0.30,
                "outer_diameter": 0.11,
                "inner_diameter": 0.04,
                "n": 6,
                "rho": 7200.0,
                "E": 1.1e11,
                "nu": 0.28,
            },
            {"length": 0.20, "outer_diameter": 0.05, "n": 4},
        ],
        "disk": [
            {"node": 2, "mass": 6.0, "polar_inertia": 0.03, "transverse_inertia": 0.017, "offset": 0.015},
            {"node": 13, "mass": 1.5},
        ],
        "station": [dict(s, node=1 if s["name"] == "1" else 12) for s in ENDS],
    }


def test_mass_properties_of_a_stepped_shaft_with_disks():
    """Mass, centre of mass, polar and transverse inertia of a stepped shaft (a hollow section of
    another material, an offset disk, an added mass) by hand, equal to the FEM's (its matrices
    projected on the rigid modes) and to the shaft's own figures, to rounding."""
    rho = [7810.0, 7200.0, 7810.0]
    pieces = [(0.0, 0.12, 0.06, 0.0), (0.12, 0.42, 0.11, 0.04), (0.42, 0.62, 0.05, 0.0)]
    m = [r * np.pi / 4 * (do**2 - di**2) * (b - a) for r, (a, b, do, di) in zip(rho, pieces)]
    zc_parts = [(a + b) / 2 for a, b, _, _ in pieces]
    mass = sum(m) + 7.5
    zc = (sum(mi * z for mi, z in zip(m, zc_parts)) + 6.0 * (0.08 + 0.015) + 1.5 * 0.62) / mass
    ip = sum(mi * (do**2 + di**2) / 8 for mi, (_, _, do, di) in zip(m, pieces)) + 0.03
    it = (
        sum(
            mi * ((b - a) ** 2 / 12 + (do**2 + di**2) / 16 + (z - zc) ** 2)
            for mi, z, (a, b, do, di) in zip(m, zc_parts, pieces)
        )
        + 0.017
        + 6.0 * (0.095 - zc) ** 2
        + 1.5 * (0.62 - zc) ** 2
    )
    sh = shaft_from_dict(stepped())
    assert (sh.mass(), sh.centre_of_mass(), sh.polar_inertia(), sh.transverse_inertia()) == pytest.approx(
        (mass, zc, ip, it), rel=1e-12
    )
    fem = RotorFem.assemble(sh)
    R = fem.rigid_modes()
    Mr = R.T @ fem.M @ R
    assert Mr[0, 0] == pytest.approx(mass, rel=1e-12) and Mr[1, 1] == pytest.approx(it, rel=1e-12)
    assert abs(Mr[0, 1]) < 1e-12 * mass  # rotation about the centre of mass
    assert (R[:, 1] @ fem.G @ R[:, 1]) == pytest.approx(ip, rel=1e-12)
    assert np.max(np.abs(fem.K @ R)) < 1e-6 * np.max(np.abs(fem.K))  # rigid modes carry no strain


def overhung_disk(omega: float, m: float, Id: float, Ip: float, L: float, d: float) -> np.ndarray:
    """Green-Stodola: the whirl frequencies [Hz] (forward > 0) of a disk on a massless cantilever."""
    E, G = STEEL["E"], STEEL["E"] / (2 * (1 + STEEL["nu"]))
    A, I = np.pi * d * d / 4, np.pi * d**4 / 64
    kGA = 6 * (1 + STEEL["nu"]) / (7 + 6 * STEEL["nu"]) * G * A
    (k11, k12), (_, k22) = np.linalg.inv(
        [[L**3 / (3 * E * I) + L / kGA, L * L / (2 * E * I)], [L * L / (2 * E * I), L / (E * I)]]
    )
    # (k11 - m w^2)(k22 - Id w^2 + Ip W w) - k12^2 = 0, a quartic in w
    p = np.polymul([-m, 0.0, k11], [-Id, Ip * omega, k22])
    p[-1] -= k12 * k12
    return np.sort(np.roots(p).real) / HZ


@pytest.mark.parametrize("speed_hz", [0.0, 150.0, 500.0])
def test_gyroscopic_split_of_an_overhung_disk(speed_hz):
    """A 20 kg disk at the tip of a (nearly massless) cantilever, clamped in the FEM by removing the
    root's degrees of freedom: its two forward and two backward whirl frequencies equal the
    hand-derived Green-Stodola ones (1e-6) at rest and at speed; forward rises, backward falls."""
    L, d, m, Id, Ip = 0.3, 0.04, 20.0, 0.12, 0.22
    sh = shaft_from_dict(
        {
            "material": {**STEEL, "rho": 1e-3},
            "section": [{"length": L, "outer_diameter": d, "n": 6}],
            "disk": [{"node": 6, "mass": m, "polar_inertia": Ip, "transverse_inertia": Id}],
            "station": [dict(s, node=0 if s["name"] == "1" else 6) for s in ENDS],
        }
    )
    full = RotorFem.assemble(sh)
    keep = slice(2, None)  # node 0 clamped: w = t = 0
    fem = RotorFem(sh, full.M[keep, keep], full.K[keep, keep], full.G[keep, keep])
    w = fem.whirl(HZ * speed_hz)
    lowest = np.sort(w[np.argsort(np.abs(w))[:4]])
    ref = overhung_disk(HZ * speed_hz, m, Id, Ip, L, d)
    assert lowest == pytest.approx(ref, rel=1e-6)
    if speed_hz:
        rest = overhung_disk(0.0, m, Id, Ip, L, d)
        assert ref[3] > rest[3] and ref[2] > rest[2] and -ref[0] < rest[3] and -ref[1] < rest[2]


def compressor() -> RotorFem:
    return RotorFem.assemble(shaft_from_dict(tomllib.loads(COMPRESSOR.read_text())))


def reduced_receptance(red, bearing: int, sensor: int, f: np.ndarray) -> np.ndarray:
    return np.array(
        [np.sum(red.C_S[sensor] * red.B_b[:, bearing] / (red.M * (red.K / red.M - (HZ * x) ** 2))) for x in f]
    )


def antiresonances(f: np.ndarray, H: np.ndarray) -> list[float]:
    """Where the (undamped, real) receptance changes sign falling towards the crossing: its zeros
    (at a resonance it changes sign rising towards it)."""
    h = H.real
    return [
        float(np.sqrt(f[k] * f[k + 1]))
        for k in range(1, len(f) - 2)
        if np.sign(h[k]) != np.sign(h[k + 1]) and abs(h[k]) < abs(h[k - 1]) and abs(h[k + 1]) < abs(h[k + 2])
    ]


def test_the_reduced_model_reproduces_the_fem():
    """The shipped compressor shaft: the reduced model's modes are orthogonal (off-diagonal terms at
    rounding), its bending frequencies the FEM's at rest and within 0.02 % at 540 Hz (forward and
    backward); with the residual modes its receptances from each bearing force to each sensor are
    within 1 % of the full FEM's at every frequency from 1 Hz to 3/4 of the highest retained mode
    (890 Hz; but within 1 % of an antiresonance of the full FEM, where |H| -> 0), and the
    antiresonances within 0.1 %. The plain truncation (Lantto's) is off by several % already below
    the first bending mode at a collocated pair: the residual modes are what makes the 1 %. (Above
    3/4 of the band the truncated modes' dynamics show: 1.4 % at 900-1000 Hz next to the
    antiresonance at 1086 Hz.)"""
    fem = compressor()
    sh = fem.shaft
    f_rest, _ = fem.bending_modes(2)
    bearings = [s.node for s in sh.stations_of("bearing")]
    sensors = [s.node for s in sh.stations_of("sensor")]
    f = np.geomspace(1.0, 0.75 * f_rest[-1], 1500)
    full = {(b, c): fem.receptance(f, bearings[b], sensors[c]) for b in range(2) for c in range(2)}
    worst = {}
    for residual in (False, True):
        red = fem.reduce(2, residual=residual)
        assert red.off_diagonal < 1e-10
        model = RotorModel.from_dict(red.rotor_data())
        assert np.sqrt(red.K[2:4] / red.M[2:4]) / HZ == pytest.approx(f_rest, rel=1e-12)
        at_speed = fem.whirl(HZ * 540.0)
        ours = model.free_free_frequencies(HZ * 540.0)
        for fw in at_speed[(at_speed > 100) & (at_speed < 1300)]:
            assert np.min(np.abs(ours - fw)) < 2e-4 * fw
        for bw in -at_speed[(at_speed < -100) & (at_speed > -1300)]:
            assert np.min(np.abs(ours - bw)) < 2e-4 * bw
        errs = []
        for b in range(2):
            for c in range(2):
                Hf = full[b, c]
                Hr = reduced_receptance(red, b, c, f)
                zeros, zeros_red = antiresonances(f, Hf), antiresonances(f, Hr)
                away = np.ones(len(f), bool)
                for z in zeros:
                    away &= np.abs(np.log(f / z)) > np.log(1.01)
                errs.append(float(np.max(np.abs(Hr - Hf)[away] / np.abs(Hf)[away])))
                if residual:
                    assert len(zeros) == len(zeros_red) and np.allclose(zeros, zeros_red, rtol=1e-3), (zeros, zeros_red)
        worst[residual] = max(errs)
    assert worst[True] < 0.01, worst
    assert worst[False] > 0.03  # the truncation alone does not make it
    assert fem.reduce(2, residual=True).names[-2:] == ["residual 1", "residual 2"]


def test_whirl_basis_against_the_full_fem():
    """The whirl frequencies rotor-fem prints and draws (the FEM projected on its lowest 40 modes)
    equal the full FEM's at 540 Hz within 1e-6."""
    from amb_cosim.orchestrator.amb.analysis.rotor_fem import whirl_table

    fem = compressor()
    table = whirl_table(fem, fem.reduce(2), HZ * 540.0)
    full = fem.whirl(HZ * 540.0)
    for row in table[1:]:
        for v in (row["forward_Hz"], row["backward_Hz"]):
            assert np.min(np.abs(full - v)) <= 1e-6 * max(abs(v), 1.0), (row, v)
    # the conical mode's forward whirl is the rigid rotor's nutation Omega I_p / I_t, but for the
    # gyroscopic coupling with the bending modes (G's off-diagonal terms): 1e-4 here
    sh = fem.shaft
    assert table[1]["forward_Hz"] == pytest.approx(540.0 * sh.polar_inertia() / sh.transverse_inertia(), rel=3e-4)
    assert table[1]["backward_Hz"] == 0.0 and table[0]["forward_Hz"] == table[0]["backward_Hz"] == 0.0


def test_bad_shaft_files_are_one_line(tmp_path):
    """Every problem of a shaft file names the key."""
    base = {
        "material": STEEL,
        "section": [{"length": 0.5, "outer_diameter": 0.05, "n": 4}],
        "station": [dict(s, node=0 if s["name"] == "1" else 4) for s in ENDS],
    }
    for change, msg in (
        (lambda d: d["section"][0].update(n=0), r"section\[0\].n: must be a positive integer"),
        (lambda d: d["section"][0].update(inner_diameter=0.06), "inner_diameter 0.06 must be below"),
        (lambda d: d["station"].pop(0), "1 bearing station"),
        (lambda d: d.update(disk=[{"node": 9, "mass": 1.0}]), r"disk\[0\].node: must be a node index 0..4"),
        (lambda d: d["material"].update(G=8e10), "give nu or G, not both"),
        (lambda d: d.update(sections=[]), "unknown key"),
    ):
        d = json.loads(json.dumps(base))
        change(d)
        with pytest.raises(ValueError, match=msg):
            shaft_from_dict(d)


@pytest.mark.slow
def test_a_generated_machine_builds_runs_and_is_analysed(tmp_path, fmu_cache):
    """rotor-fem on the shipped compressor shaft with --like lantto: a machine folder with the
    generated rotor.toml, the pictures and the Lantto actuator and controllers; it builds, the
    hammer with the Eq 34 controller recovers, `analyze` reports it stable with the critical
    speeds (Eq 11) of the FEM's Campbell diagram, the copied tune file tunes it (quick); a bad
    shaft file is one line, exit 2."""
    out = tmp_path / "compressor"
    r = cli("rotor-fem", str(COMPRESSOR), "-o", str(out), "--like", str(SHIPPED), "--json", str(tmp_path / "fem.json"))
    assert r.returncode == 0, r.stderr
    assert "mass             79.4957 kg" in r.stdout and "bending 652.8, 1187.6 Hz" in r.stdout
    assert "at 540 Hz" in r.stdout  # the template's max_speed
    fig = json.loads((tmp_path / "fem.json").read_text())
    for f in (
        "rotor.toml",
        "machine.toml",
        "actuator.toml",
        "controllers.toml",
        "system.ssd",
        "hammer.toml",
        "rotor_shaft.png",
        "rotor_campbell.png",
    ):
        assert (out / f).is_file(), f
    assert (out / "rotor_shaft.png").stat().st_size > 20_000 and (out / "rotor_campbell.png").stat().st_size > 20_000
    # every run file of the template is copied with the files it names (input tables), and reads
    from amb_cosim.orchestrator.engine.config.runfile import read_run

    runs = [f.name for f in SHIPPED.glob("*.toml") if "system" in tomllib.loads(f.read_text())]
    assert "hammer_halfsine.toml" in runs
    for name in runs:
        cfg = read_run(out / name)
        assert all(t.table.file.parent == out for t in cfg.inputs), name
    assert cli("build", "--machine", str(out)).returncode == 0
    r = cli("run", str(out / "hammer.toml"), "-o", str(tmp_path / "hammer.mcap"))
    assert r.returncode == 0, r.stderr
    assert "status           ok" in r.stdout
    r = cli("analyze", str(out / "hammer.toml"), "-o", str(tmp_path / "an"), "--json", str(tmp_path / "an.json"))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "an.json").read_text())
    crit = res["unsupported_critical_speeds_hz"]
    assert crit == pytest.approx(fig["critical_speeds_fem_Hz"], rel=2e-3)
    assert crit[0] == pytest.approx(670.8, abs=0.5)
    assert all(s["stable"] for s in res["speeds"].values())
    # the template's tune file came along and tunes this machine's controller with the same command
    r = cli("tune", str(out / "tuning" / "eq34.toml"), "--quick", "-o", str(tmp_path / "tune"), "--workers", "1")
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "tune" / "points.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6 and {float(x["tuned.speed_Hz"]) for x in rows} == {0.0, 540.0}
    assert "eq34_robust" in tomllib.loads((tmp_path / "tune" / "controllers.toml").read_text())
    assert "co-simulated: 6 " in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(COMPRESSOR.read_text().replace('kind = "sensor"\nname = "2"', 'kind = "sensor"\nname = "1"'))
    r = cli("rotor-fem", str(bad), "-o", str(tmp_path / "bad"))
    assert r.returncode == 2 and "a station name is given twice" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_shaft_schema_names_the_key():
    """The schema a shaft file is read through (before the drawing is built) names the key."""
    from amb_cosim.orchestrator.amb.analysis.shaft_schema import check_shaft
    from amb_cosim.orchestrator.engine.errors import UserError

    base = tomllib.loads(COMPRESSOR.read_text())
    for change, msg in (
        (lambda d: d["section"][1].update(lenght=0.1), r"shaft: section\[1\].lenght: extra inputs are not permitted"),
        (lambda d: d["station"][0].update(kind="magnet"), r"station\[0\].kind: input should be 'bearing', 'sensor'"),
        (lambda d: d["material"].update(rho=-1.0), r"material.rho: input should be greater than or equal to 1"),
        (
            lambda d: d["section"][0].update(length=6e-209),
            r"section\[0\].length: input should be greater than or equal to 0.000001, got 6e-209",
        ),
    ):
        d = json.loads(json.dumps(base))
        change(d)
        with pytest.raises(UserError, match=msg):
            check_shaft(d, "shaft")
