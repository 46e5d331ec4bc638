"""Robustness sweeps on Dask (`amb-cosim sweep`): the shipped gain sweep's verdicts against the
analysis' gain range, its rows against single runs of the same points, the Monte-Carlo over the
uncertainty set against each point's analysis, limit cycles, a killed sweep that resumes to the
same table, a failing point that is one row, the point generators."""

import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import tomli_w

from amb_cosim.models import SHIPPED
from amb_cosim.orchestrator.engine.readback.readback import read_signals
from amb_cosim.orchestrator.sweeps.spec import read_sweep

from conftest import cli

GAIN = SHIPPED / "sweeps" / "gain.toml"
UNCERTAINTY = SHIPPED / "sweeps" / "uncertainty.toml"
VOLATILE = ("wall_time", "mcap")  # what differs between two runs of the same point


def stable(rows: list[dict]) -> list[dict]:
    """The rows without what differs between two runs of the same point."""
    return [{k: v for k, v in x.items() if k not in VOLATILE} for x in rows]


def paced_gain_sweep(folder: Path) -> Path:
    """The shipped gain sweep over a copy of its run paced at 0.2 x real time: each 0.1 s point
    takes at least 0.5 s of wall time on any machine, so a test that sees the first row written
    knows more rows are still to come (the rows are those of the unpaced sweep)."""
    run = tomllib.loads((SHIPPED / "hammer.toml").read_text())
    run.update(system=(SHIPPED / "system.ssd").as_posix(), realtime=0.2)
    (folder / "paced.toml").write_text(tomli_w.dumps(run))
    sweep = tomllib.loads(GAIN.read_text())
    sweep["run"] = (folder / "paced.toml").as_posix()
    (folder / "paced_gain.toml").write_text(tomli_w.dumps(sweep))
    return folder / "paced_gain.toml"


def first_row_then(p: subprocess.Popen, journal: Path, sig: int) -> None:
    """Send ``sig`` to ``p``'s process group once the sweep's journal holds its first row."""
    deadline = time.time() + 300
    while time.time() < deadline and not (journal.is_file() and journal.read_text().count("\n") >= 1):
        time.sleep(0.05)
    os.killpg(p.pid, sig)


def table(folder: Path) -> list[dict]:
    return pq.read_table(folder / "results.parquet").to_pylist()


@pytest.fixture(scope="module")
def gain_sweep(tmp_path_factory, fmu_cache):
    out = tmp_path_factory.mktemp("gain")
    r = cli("sweep", str(GAIN), "-o", str(out), "--workers", "2", "-q")
    assert r.returncode == 0, r.stderr
    return out, table(out)


@pytest.mark.xdist_group("gain-sweep")  # (on the worker that ran the shipped gain sweep)
@pytest.mark.slow
def test_gain_sweep_verdicts_agree_with_the_gain_range(gain_sweep):
    """Linear actuator, hammer of 2.5 N s, 0.1 s: a point recovers exactly when its gain lies in
    the analysis' gain range at zero speed (0.35-3.11 for Eq 34): 0.30 and 3.4 diverge (the
    stator poles or the clearance-multiple limit), 0.45, 1.0 and 2.5 recover; the sweep's per-point analysis says the
    same; the stability map and the sensitivity envelope are drawn."""
    from amb_cosim.components.analysis.margins import gain_range
    from amb_cosim.orchestrator.amb.analysis.analyze import loop_from_run

    loop, _, _ = loop_from_run(SHIPPED / "hammer.toml")
    lo, hi = gain_range(loop, 0.0)
    _, rows = gain_sweep
    assert [r["controller.gain"] for r in rows] == [0.3, 0.45, 1.0, 2.5, 3.4]
    for r in rows:
        assert (r["status"] == "ok") == (lo < r["controller.gain"] < hi), (r, lo, hi)
        # the sweep's own analysis of the point (its loop from the point's FMUs and values) agrees
        assert r["analysis.speed_Hz"] == 0.0
        assert r["analysis.stable"] == (r["status"] == "ok") == (r["analysis.pole_real"] < 0)
        assert (r["analysis.gain_min"], r["analysis.gain_max"]) == pytest.approx((lo, hi), rel=1e-9)
        assert (r["analysis.zone"] == "unstable") == (r["status"] != "ok")
        if r["status"] == "ok":
            assert 1.0 < r["analysis.S_peak"] < 10.0
    assert [r["status"] for r in rows] == ["diverged", "ok", "ok", "ok", "diverged"]
    assert all(
        "limit reached: rotor.y_" in r["reason"] or "(the rotor on the stator poles)" in r["reason"]
        for r in rows
        if r["status"] == "diverged"
    )
    assert all(r["mcap"] for r in rows if r["status"] != "ok") and not any(
        r["mcap"] for r in rows if r["status"] == "ok"
    )
    folder, _ = gain_sweep
    assert (folder / "stability_map.png").stat().st_size > 10_000
    assert (folder / "sensitivity_envelope.png").stat().st_size > 10_000


@pytest.mark.xdist_group("gain-sweep")  # (on the worker that ran the shipped gain sweep)
@pytest.mark.slow
@pytest.mark.parametrize("index", [1, 4])
def test_rows_equal_single_runs(gain_sweep, tmp_path, index):
    """A recovering and a diverging point run alone through `amb-cosim run`: the same status and
    message, and peaks equal to the row's bit for bit."""
    _, rows = gain_sweep
    row = rows[index]
    run = tmp_path / "single.toml"
    base = (
        (SHIPPED / "hammer.toml")
        .read_text()
        .replace('system = "system.ssd"', f'system = "{(SHIPPED / "system.ssd").as_posix()}"')
    )
    base = base.replace("stop_time = 0.3 ", "stop_time = 0.1 ").replace("linear = false", "linear = true")
    base = base.replace(
        "[parameters.actuator]", f"[parameters.controller]\ngain = {row['controller.gain']!r}\n\n[parameters.actuator]"
    )
    run.write_text(base)
    out = tmp_path / "single.mcap"
    r = cli("run", str(run), "-o", str(out), "-q")
    assert r.returncode == (0 if row["status"] == "ok" else 1), r.stderr
    if row["status"] != "ok":
        assert row["reason"] in r.stderr
    sig = read_signals(out)["/rotor"]
    for c in ("1x", "2x", "1y", "2y"):
        assert row[f"peak.rotor.y_{c}"] == float(np.max(np.abs(sig[f"y_{c}"])))


@pytest.mark.xdist_group("gain-sweep")  # (on the worker that ran the shipped gain sweep)
@pytest.mark.slow
def test_a_batched_sweep_gives_the_same_table(gain_sweep, tmp_path):
    """--batch 2: three tasks for the five points, the same rows; --batch 0 is refused in one line."""
    out = tmp_path / "batched"
    r = cli("sweep", str(GAIN), "-o", str(out), "--workers", "2", "--batch", "2", "-q")
    assert r.returncode == 0, r.stderr

    assert stable(table(out)) == stable(gain_sweep[1])
    r = cli("sweep", str(GAIN), "-o", str(tmp_path / "none"), "--batch", "0", "-q")
    assert r.returncode == 2 and "--batch must be a positive number" in r.stderr


@pytest.mark.xdist_group("gain-sweep")  # (on the worker that ran the shipped gain sweep)
@pytest.mark.slow
def test_a_killed_sweep_resumes_to_the_same_table(gain_sweep, tmp_path):
    """The gain sweep on one worker, killed (SIGKILL to the whole process group) after its first
    finished point: the re-run runs only the rest, and the table equals the uninterrupted one's."""
    out = tmp_path / "killed"
    sweep = paced_gain_sweep(tmp_path)
    exe = Path(sys.executable).with_name("amb-cosim")
    p = subprocess.Popen(
        [str(exe), "sweep", str(sweep), "-o", str(out), "--workers", "1", "-q"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    journal = out / "points.jsonl"
    first_row_then(p, journal, signal.SIGKILL)
    p.wait()
    before = journal.read_text().count("\n")
    assert 1 <= before < 5 and not (out / "results.parquet").exists()
    r = cli("sweep", str(sweep), "-o", str(out), "--workers", "1", "-q")
    assert r.returncode == 0, r.stderr
    assert f"({before} from an earlier run, {5 - before} run now)" in r.stdout

    assert stable(table(out)) == stable(gain_sweep[1])


@pytest.mark.xdist_group("gain-sweep")  # (on the worker that ran the shipped gain sweep)
@pytest.mark.slow
def test_a_torn_journal_line_is_run_again(gain_sweep, tmp_path):
    """A sweep killed while it wrote a row leaves a line without its newline: the resumed sweep
    runs that point again (before, the next row was glued to the torn line and lost), and the
    table equals the uninterrupted one's."""
    import shutil

    out = tmp_path / "torn"
    shutil.copytree(gain_sweep[0], out)
    journal = out / "points.jsonl"
    lines = journal.read_bytes().splitlines(keepends=True)
    journal.write_bytes(b"".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # 3 rows and half of one
    (out / "results.parquet").unlink()
    r = cli("sweep", str(GAIN), "-o", str(out), "--workers", "1", "-q")
    assert r.returncode == 0, r.stderr
    assert "(3 from an earlier run, 2 run now)" in r.stdout, r.stdout

    assert stable(table(out)) == stable(gain_sweep[1])
    assert all(line.endswith(b"\n") for line in journal.read_bytes().splitlines(keepends=True))


@pytest.mark.slow
def test_ctrl_c_keeps_the_finished_rows_and_an_existing_scheduler_finishes(tmp_path, fmu_cache):
    """SIGINT to the sweep's process group (a terminal's Ctrl-C) after the first row: exit 130,
    the finished rows in the table, no worker left running, one line saying how to resume; the
    rest then runs on an existing Dask scheduler (`--scheduler`) and completes the table."""
    from dask.distributed import LocalCluster

    out = tmp_path / "int"
    sweep = paced_gain_sweep(tmp_path)
    exe = Path(sys.executable).with_name("amb-cosim")
    p = subprocess.Popen(
        [str(exe), "sweep", str(sweep), "-o", str(out), "--workers", "1", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    first_row_then(p, out / "points.jsonl", signal.SIGINT)
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == 130, stderr
    assert "sweep interrupted" in stderr and "again to resume" in stderr and "Traceback" not in stderr
    done = len(table(out))
    assert 1 <= done < 5

    def alive():  # processes of that session still running (zombies are only unreaped)
        ps = subprocess.run(
            ["ps", "-o", "stat=", "-s", str(p.pid)], capture_output=True, text=True, check=False
        ).stdout.split()
        return [x for x in ps if not x.startswith("Z")]

    deadline = time.time() + 15
    while alive() and time.time() < deadline:
        time.sleep(0.2)
    assert alive() == []  # no worker process of that session left
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        r = cli("sweep", str(sweep), "-o", str(out), "--scheduler", cluster.scheduler_address, "-q")
    assert r.returncode == 0, r.stderr
    assert f"({done} from an earlier run, {5 - done} run now)" in r.stdout
    assert [x["status"] for x in table(out)] == ["diverged", "ok", "ok", "ok", "diverged"]


@pytest.mark.slow
def test_a_sweep_leaves_no_folder_in_the_temp_directory(tmp_path, fmu_cache):
    """The FMU copies each worker writes live in its Dask scratch folder and go with the worker."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    sweep = tmp_path / "two.toml"
    sweep.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\n[parameters]\n"stop_time" = [0.005]\n'
        '"controller.gain" = [1.0, 1.1]\n'
    )
    r = cli("sweep", str(sweep), "-o", str(tmp_path / "out"), "--workers", "2", "-q", env={"TMPDIR": str(scratch)})
    assert r.returncode == 0, r.stderr
    left = [p.name for p in scratch.rglob("*") if p.name.startswith("amb-cosim-sweep-")]
    assert left == [], left


@pytest.mark.slow
def test_a_failing_point_is_a_row_and_the_rest_complete(tmp_path, fmu_cache):
    """An unknown controller design at one point: that row is `failed` with the FMU's reason; the
    other points run; a second sweep into the same folder is refused in one line."""
    sweep = tmp_path / "designs.toml"
    sweep.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\n[parameters]\n"stop_time" = [0.02]\n'
        '"controller.design" = ["eq34", "nope", "eq34"]\n"controller.gain" = [1.0]\n'
    )
    out = tmp_path / "res"
    r = cli("sweep", str(sweep), "-o", str(out), "--workers", "2", "-q")
    assert r.returncode == 0, r.stderr
    rows = table(out)
    assert [x["status"] for x in rows] == ["ok", "failed", "ok"]
    assert "unknown controller design 'nope'" in rows[1]["reason"] and "\n" not in rows[1]["reason"]
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 4 and csv[0].startswith('"index","stop_time","controller.design","controller.gain","status"')
    other = tmp_path / "other.toml"
    other.write_text(sweep.read_text().replace("[1.0]", "[1.5]"))
    r = cli("sweep", str(other), "-o", str(out), "-q")
    assert r.returncode == 2 and "holds the results of another sweep" in r.stderr


def test_point_generators(tmp_path):
    """grid: the product in the order given (the last fastest), ranges as linspace; random: the
    seed's draws inside the ranges; latin: one point per stratum of every range; bad files: one line."""
    f = tmp_path / "s.toml"
    f.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\n[parameters]\n"a.x" = [1, 2]\n'
        '"b.y" = { from = 0.0, to = 1.0, n = 3 }\n'
    )
    sw = read_sweep(f)
    assert [(p["a.x"], p["b.y"]) for p in sw.points] == [(1, 0.0), (1, 0.5), (1, 1.0), (2, 0.0), (2, 0.5), (2, 1.0)]
    f.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\nmode = "latin"\nn = 8\nseed = 3\n[parameters]\n'
        '"b.y" = { from = 10.0, to = 20.0 }\n"c.z" = ["p", "q"]\n'
    )
    sw = read_sweep(f)
    y = sorted(p["b.y"] for p in sw.points)
    assert len(y) == 8 and all(10 + 10 * k / 8 <= v < 10 + 10 * (k + 1) / 8 for k, v in enumerate(y))
    assert sorted(p["c.z"] for p in sw.points) == ["p"] * 4 + ["q"] * 4
    assert read_sweep(f).points == sw.points  # the random seed decides
    f.write_text(f.read_text().replace('mode = "latin"', 'mode = "random"'))
    r1 = read_sweep(f).points
    assert all(10.0 <= p["b.y"] <= 20.0 for p in r1) and r1 != sw.points
    from amb_cosim.orchestrator.engine.errors import UserError

    for body, msg in (
        ('[parameters]\n"x" = [1]\n', "neither instance.parameter"),
        ('mode = "random"\n[parameters]\n"a.b" = [1]\n', "needs n"),
        ('[parameters]\n"a.b" = { from = 0.0, to = 1.0 }\n', "needs n"),
    ):
        f.write_text(f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\n' + body)
        with pytest.raises(UserError, match=msg):
            read_sweep(f)


def uncertainty_variant(tmp_path, n: int, factors: tuple[float, float] = (0.5, 1.5)) -> Path:
    """The shipped Monte-Carlo with n draws and the force factors over ``factors``."""
    text = (
        UNCERTAINTY.read_text()
        .replace("n = 100", f"n = {n}")
        .replace('run = "../hammer.toml"', f'run = "{(SHIPPED / "hammer.toml").as_posix()}"')
        .replace("from = 0.5, to = 1.5", f"from = {factors[0]}, to = {factors[1]}")
    )
    f = tmp_path / "uncertainty.toml"
    f.write_text(text)
    return f


@pytest.mark.slow
def test_the_uncertainty_set_is_stable_at_both_speeds(tmp_path, fmu_cache):
    """Lantto Sec 3.3-3.4: the Eq 34 controller keeps the loop stable over the whole uncertainty
    set of Appendix A (current stiffness 0.5-1.5 per channel, 10 % x-y coupling, 5 deg lag, sensors
    +/-10 %) at 0 and 540 Hz. Each draw runs at both speeds; every point recovers in co-simulation
    and its analysis (the same FMUs and values) finds it stable; the envelope is drawn."""
    out = tmp_path / "mc"
    r = cli("sweep", str(uncertainty_variant(tmp_path, 8)), "-o", str(out), "--workers", "2", "-q")
    assert r.returncode == 0, r.stderr
    rows = table(out)
    assert len(rows) == 16 and [x["draw"] for x in rows] == [k // 2 for k in range(16)]
    assert [x["analysis.speed_Hz"] for x in rows] == pytest.approx([0.0, 540.0] * 8)
    for a, b in zip(rows[::2], rows[1::2]):  # one draw, two speeds
        assert {k: v for k, v in a.items() if k.startswith("actuator.")} == {
            k: v for k, v in b.items() if k.startswith("actuator.")
        }
    for x in rows:
        assert x["rotor.sensor_gain_1x"] == x["rotor.sensor_gain_1y"] and 0.9 <= x["rotor.sensor_gain_1x"] <= 1.1
        assert x["rotor.sensor_gain_2x"] == x["rotor.sensor_gain_2y"]
        assert x["status"] == "ok" and x["analysis.stable"] and x["analysis.pole_real"] < 0, x
        assert x["analysis.gain_min"] < 1.0 < x["analysis.gain_max"]
    assert len({x["actuator.force_factor_1x"] for x in rows}) == 8
    assert (out / "sensitivity_envelope.png").stat().st_size > 10_000


@pytest.mark.slow
def test_verdicts_over_a_wider_set_agree_with_each_points_analysis(tmp_path, fmu_cache):
    """With force factors 0.25-3 some draws leave the stable set: a point recovers in co-simulation
    exactly where its own linear analysis (force factors, coupling, lag and sensor gains of that
    point) has all closed-loop poles in the left half plane."""
    out = tmp_path / "wide"
    r = cli("sweep", str(uncertainty_variant(tmp_path, 12, (0.25, 3.0))), "-o", str(out), "--workers", "2", "-q")
    assert r.returncode == 0, r.stderr
    rows = table(out)
    for x in rows:
        assert (x["status"] == "ok") == x["analysis.stable"], x
        assert x["status"] in ("ok", "diverged")
    verdicts = [x["status"] for x in rows]
    assert verdicts.count("ok") >= 4 and verdicts.count("diverged") >= 2, verdicts


@pytest.mark.slow
def test_a_large_signal_limit_cycle_is_its_own_verdict(tmp_path, fmu_cache):
    """Nonlinear actuator at 150 V: at gain 2.5 the hammer dies out; at 3.5 (beyond the linear
    gain range) the voltage-saturated loop neither decays nor diverges but oscillates with a
    constant swing: `limit_cycle`, orange on the map."""
    sweep = tmp_path / "lc.toml"
    sweep.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\nnative = true\n[parameters]\n'
        '"stop_time" = [0.3]\n"actuator.V_max" = [150.0]\n"controller.gain" = [2.5, 3.5]\n'
        '[outputs]\npeak = ["rotor.y_*"]\nanalysis = true\n'
    )
    out = tmp_path / "res"
    r = cli("sweep", str(sweep), "-o", str(out), "--workers", "2", "-q")
    assert r.returncode == 0, r.stderr
    assert "1 ok, 1 limit cycle, 0 diverged, 0 failed" in r.stdout
    ok, cycle = table(out)
    assert ok["status"] == "ok" and cycle["status"] == "limit_cycle"
    assert "reversals" in cycle["reason"] and not cycle["analysis.stable"]
    assert (out / "stability_map.png").stat().st_size > 10_000


def test_the_limit_cycle_rule_on_known_signals():
    """A constant-amplitude sine is a cycle; a decaying one (-20 /s), a slow creep (an integrator's
    mode, with a trace of oscillation) and a channel at numerical dust next to a moving one are not."""
    from amb_cosim.orchestrator.sweeps.point import Swing, sustained

    t = np.linspace(0.0, 0.2, 20001)

    def swing(y):
        s = Swing((0.1, 0.15))
        for k in range(0, len(t), 4096):  # in blocks, as the compiled loop hands them
            s.add(t[k : k + 4096], y[k : k + 4096])
        return s

    sine = 1e-4 * np.sin(2 * np.pi * 150 * t)
    assert sustained({"y": swing(sine)}) is not None
    assert "reversals" in sustained({"y": swing(sine)})
    assert sustained({"y": swing(sine * np.exp(-20 * t))}) is None
    assert sustained({"y": swing(1e-5 * np.exp(-3.3 * t) + 1e-9 * np.sin(2 * np.pi * 150 * t))}) is None
    assert sustained({"x": swing(sine * np.exp(-20 * t)), "y": swing(1e-19 * np.sin(2 * np.pi * 150 * t))}) is None
    assert swing(sine).reversals == 15  # the 15 extrema of 7.5 periods of 150 Hz in 50 ms


def test_tied_and_crossed_parameters(tmp_path):
    """A comma-separated key is one dimension (each name a column, one value); [cross] runs each
    draw at every combination, draw-major, with its draw index; misuse is one line."""
    f = tmp_path / "s.toml"
    f.write_text(
        f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\nmode = "random"\nn = 3\n[parameters]\n'
        '"a.x, a.y" = { from = 0.0, to = 1.0 }\n"b.z" = [5]\n[cross]\n"c.w" = [1.0, 2.0]\n'
    )
    sw = read_sweep(f)
    assert sw.names == ["a.x", "a.y", "b.z", "c.w"]
    assert [p["draw"] for p in sw.points] == [0, 0, 1, 1, 2, 2]
    assert [p["c.w"] for p in sw.points] == [1.0, 2.0] * 3
    assert all(p["a.x"] == p["a.y"] for p in sw.points) and len({p["a.x"] for p in sw.points}) == 3
    assert sw.points[0]["a.x"] == sw.points[1]["a.x"]
    from amb_cosim.orchestrator.engine.errors import UserError

    base = f'run = "{(SHIPPED / "hammer.toml").as_posix()}"\n'
    for body, msg in (
        ('[parameters]\n"a.x" = [1]\n[cross]\n"c.w" = [1.0]\n', "cross is for mode"),
        ('mode = "latin"\nn = 2\n[parameters]\n"a.x, a.x" = [1]\n', "given twice"),
        ('mode = "latin"\nn = 2\n[parameters]\n"a.x" = [1]\n[cross]\n"a.x" = [2]\n', "given twice"),
    ):
        f.write_text(base + body)
        with pytest.raises(UserError, match=msg):
            read_sweep(f)
