"""Robust tuning (`amb-cosim tune`): the named numbers of a design, the loop set against the
single loop it batches, a quick tuning of a detuned Eq 34 (Lantto 1999) that must improve it,
whose written design `analyze` reads back to the same figures, that resumes from its journal,
and bad tune files that are one line."""

import csv
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from amb_cosim.components.analysis.loop_set import LoopSet
from amb_cosim.components.analysis.margins import sensitivity_sigma
from amb_cosim.components.controllers.position import ControllerDesign
from amb_cosim.components.controllers.tunable import parameter_values, with_values
from amb_cosim.models import SHIPPED

from conftest import cli

TUNE = SHIPPED / "tuning" / "eq34.toml"
DESIGNS = tomllib.loads((SHIPPED / "controllers.toml").read_text())
#: Eq 34 detuned: C1's derivative gain and the low-pass damping of both blocks cut
DETUNED = {"C1.pid.kd": 35.0, "C1.lowpass2.zeta": 0.1, "C2.lowpass2.zeta": 0.12}
#: what the quick tuning may change: the detuned numbers and the proportional gain
QUICK_TUNABLES = ("C1.pid.kp", "C1.pid.kd", "C1.lowpass2.zeta", "C2.pid.kd", "C2.lowpass2.zeta")


def test_a_design_names_its_numbers():
    """Every number of a design is named by block, factor kind and parameter; a changed copy
    leaves the original alone; an unknown name is refused with the names there are."""
    eq34 = DESIGNS["eq34"]
    v = parameter_values(eq34)
    assert v["C1.pid.kp"] == 25000.0 and v["C2.biquad.f_den"] == 800.0 and v["alpha1_deg"] == -45.0
    assert "structure" not in v and not any(k.endswith(".kind") for k in v)
    assert parameter_values(DESIGNS["eq20B"])["C.lag.tau"] == 0.00028
    changed = with_values(eq34, {"C1.pid.kd": 40.0})
    assert changed["C1"][1]["kd"] == 40.0 and eq34["C1"][1]["kd"] == 55.0
    twice = {"structure": "decentralized", "C": [{"kind": "lag", "tau": 1e-3}, {"kind": "lag", "tau": 2e-3}]}
    assert parameter_values(twice) == {"C.lag.tau": 1e-3, "C.lag2.tau": 2e-3}
    with pytest.raises(ValueError, match="no parameter 'C3.pid.kp'.*C1.pid.kp"):
        with_values(eq34, {"C3.pid.kp": 1.0})


def test_the_loop_set_is_the_loop(fmu_dir):
    """The batched figures of a candidate over points of the Fig A4 set equal those of each
    point's own loop with that controller (sigma_max(S) on the grid, the poles)."""
    from amb_cosim.orchestrator.amb.analysis.analyze import loop_from_run
    from amb_cosim.orchestrator.sweeps.analysis import instance_parameters
    from amb_cosim.orchestrator.tuning.spec import read_tune

    tune = read_tune(TUNE, quick=True)
    built = [loop_from_run(tune.run, parameters=instance_parameters(p)) for p in tune.points[:4]]
    w = 2 * np.pi * np.geomspace(5.0, 2000.0, 300)
    ls = LoopSet([b[0] for b in built], [b[2]["omega"] for b in built], [b[1] for b in built], w)
    cand = ControllerDesign.from_dict("detuned", with_values(DESIGNS["eq34"], DETUNED))
    sigma = ls.sensitivity_sigma(cand)
    peaks = ls.sensitivity_peaks(cand, floor=1.5)
    poles = ls.poles(cand, 2.0)
    for k, (loop, gain, desc) in enumerate(built):
        one = loop.with_controller(cand)
        own = sensitivity_sigma(one, desc["omega"], w, "output", gain)
        assert sigma[k] == pytest.approx(own, rel=1e-9)
        assert peaks[k, 0] == pytest.approx(own.max(), rel=1e-9) and int(peaks[k, 1]) == int(np.argmax(own))
        assert np.sort_complex(poles[k]) == pytest.approx(
            np.sort_complex(one.poles(desc["omega"], 2.0 * gain)), rel=1e-7
        )
    assert sigma.max() > 1.5  # the floor was below the peaks: the exact branch ran


def _quick_file(tmp_path: Path) -> Path:
    """The shipped tune file with the detuned start, its run where the shipped machine has it."""
    doc = tomllib.loads(TUNE.read_text())
    doc["run"] = str(SHIPPED / "hammer.toml")
    doc["tunables"] = {k: v for k, v in doc["tunables"].items() if k in QUICK_TUNABLES}
    doc["start"] = DETUNED
    doc["constraints"] = {"gain_range": [0.8, 1.5]}
    doc["quick"] = {"n": 3, "generations": 6, "population": 5}
    f = tmp_path / "detuned.toml"
    f.write_text(tomli_w.dumps(doc))
    return f


def _rows(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_a_quick_tuning_improves_a_detuned_eq34_and_analyze_agrees(tmp_path, fmu_cache):
    """`tune --quick` of the detuned Eq 34 (zone D at each of the six points of the Fig A4 set it
    is tuned over, a worst sigma(S) peak above 10) with five tunables: every point stable with
    the tuned design and in zone A or B, the worst peak below 3.5 and down by at least 70 %, the
    co-simulated hammer at 150 V recovering at every point; `analyze` of the written run at a
    point of the set gives the tuner's figures; a second run replays every candidate from the
    journal."""
    f = _quick_file(tmp_path)
    out = tmp_path / "out"
    r = cli("tune", str(f), "--quick", "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "co-simulated: 6 ok" in r.stdout
    rows = _rows(out / "points.csv")
    assert len(rows) == 6
    assert all(x["start.zone"] == "D" for x in rows)
    before = max(float(x["start.S_peak"]) for x in rows if x["start.stable"] == "True")
    assert all(x["tuned.stable"] == "True" and x["tuned.zone"] in ("A", "B") for x in rows)
    after = max(float(x["tuned.S_peak"]) for x in rows)
    assert before > 10.0 and after < 3.5 and after < 0.3 * before, (before, after)
    assert all(x["tuned.cosim"] == "ok" for x in rows)
    # the written design is the one evaluated, in the machine's controllers file format
    designs = tomllib.loads((out / "controllers.toml").read_text())
    assert set(DESIGNS) < set(designs)
    tuned = parameter_values(designs["eq34_robust"])
    cands = _rows(out / "candidates.csv")
    best = min((c for c in cands if c["stage"] == "tuned"), key=lambda c: float(c["value"]))
    for name in tomllib.loads(f.read_text())["tunables"]:
        assert tuned[name] == pytest.approx(float(best[name]), rel=1e-12), name
    # analyze of the tuned run at the worst point: the tuner's numbers
    worst = max(rows, key=lambda x: float(x["tuned.S_peak"]))
    run = tomllib.loads((out / "eq34_robust_run.toml").read_text())
    for name, value in worst.items():
        if "." in name and name.split(".", 1)[0] in ("actuator", "rotor"):
            inst, par = name.split(".", 1)
            v = {"True": True, "False": False}.get(value, value)
            run.setdefault("parameters", {}).setdefault(inst, {})[par] = v if isinstance(v, bool) else float(v)
    point_run = out / "point_run.toml"
    point_run.write_text(tomli_w.dumps(run))
    speed = float(worst["tuned.speed_Hz"])
    r = cli(
        "analyze",
        str(point_run),
        "--speeds",
        f"{speed:g}",
        "-o",
        str(tmp_path / "an"),
        "--json",
        str(tmp_path / "an.json"),
    )
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "an.json").read_text())["speeds"][f"{speed:g}"]
    assert res["sensitivity"]["output"]["peak"] == pytest.approx(float(worst["tuned.S_peak"]), rel=1e-4)
    assert res["gain_range"] == pytest.approx(
        [float(worst["tuned.gain_min"]), float(worst["tuned.gain_max"])], rel=1e-9
    )
    # resumed: nothing evaluated again, the same result
    r2 = cli("tune", str(f), "--quick", "-o", str(out), "--workers", "1")
    assert r2.returncode == 0, r2.stderr
    assert len(_rows(out / "candidates.csv")) == len(cands)
    assert [x["tuned.S_peak"] for x in _rows(out / "points.csv")] == [x["tuned.S_peak"] for x in rows]


def test_bad_tune_files_are_one_line(tmp_path):
    """A tunable the design has not, bounds the wrong way round and an unknown goal: exit 2,
    one line naming the file and the key."""
    base = tomllib.loads(TUNE.read_text())
    base["run"] = str(SHIPPED / "hammer.toml")
    cases = [
        (lambda d: d["tunables"].update({"C1.pid.kz": {"from": 1.0, "to": 2.0}}), "no parameter 'C1.pid.kz'"),
        (lambda d: d["tunables"].update({"C1.pid.kd": {"from": 2.0, "to": 1.0}}), 'tunables."C1.pid.kd"'),
        (lambda d: d.update(goal={"noise": 1.0}), "unknown metric 'noise'"),
        (lambda d: d["constraints"].update(gain_range=[1.5, 2.0]), "gain_range"),
    ]
    for k, (change, msg) in enumerate(cases):
        d = json.loads(json.dumps(base))
        change(d)
        f = tmp_path / f"bad{k}.toml"
        f.write_text(tomli_w.dumps(d))
        r = cli("tune", str(f), "--quick", "-o", str(tmp_path / f"out{k}"), "--workers", "1", "--no-verify")
        assert r.returncode == 2, (msg, r.stdout, r.stderr)
        assert msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.slow
def test_continuation_and_tradeoff_stages(tmp_path, fmu_cache):
    """A continuation stage before the file's constraints and two trade-off stages after them, each
    its own stage in the journal; the report's trade-off lists the file's range and the trade-off
    ranges (not the continuation's), with the widest first searched after the file's."""
    doc = tomllib.loads(_quick_file(tmp_path).read_text())
    doc["set"]["n"] = 1
    doc["search"] = {
        "generations": 2,
        "population": 2,
        "polish": 0,
        "continuation": [1.2],
        "tradeoff": [1.4, 1.1],
        "stage_generations": 1,
    }
    f = tmp_path / "stages.toml"
    f.write_text(tomli_w.dumps(doc))
    r = cli("tune", str(f), "-o", str(tmp_path / "out"), "--workers", "1", "--no-verify")
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "out" / "candidates.csv")
    assert (
        rows[0]["stage"] == "tuned" and rows[0]["generation"] == "0"
    )  # the starting design, under the file's constraints
    stages = list(dict.fromkeys(c["stage"] for c in rows[1:]))
    assert stages == [
        "continuation: gain range 0.833-1.2",
        "tuned",
        "trade-off: gain range 0.714-1.4",
        "trade-off: gain range 0.909-1.1",
    ]
    report = (tmp_path / "out" / "report.md").read_text()
    table = report.split("## Trade-off")[1].split("![trade-off]")[0]
    assert [line.split("|")[1].strip() for line in table.splitlines() if line.startswith("| 0.")] == [
        "0.909 - 1.1",
        "0.714 - 1.4",
        "0.8 - 1.5",
    ]
    assert (tmp_path / "out" / "tradeoff.png").stat().st_size > 10_000
