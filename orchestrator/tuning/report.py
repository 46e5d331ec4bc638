"""The tuning's report: the starting and the tuned design side by side over the set (every
point's linear figures by :func:`..sweeps.analysis.loop_figures`, the function of the sweeps'
analysis, from the same loops as the search), the trade-off over the gain range, the
co-simulation verdicts, and what the search cost; with pictures of the sensitivity envelopes,
the trade-off and the hammer response."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...components.controllers.position import ControllerDesign
from ..engine.readback.readback import read_signals
from ..sweeps.analysis import FREQUENCIES, loop_figures
from ..sweeps.pictures import save_picture, zone_lines

HZ = 2 * math.pi
ZONES = ("A", "B", "C", "D", "unstable")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def point_rows(problem, designs: dict[str, ControllerDesign], points: list[dict]) -> list[dict]:
    """One row per point: its set values and, per design label, the figures of
    :func:`loop_figures` (``<label>.stable``, ``<label>.S_peak``, ...) and the sigma_max(S) curve
    (``_sigma.<label>``)."""
    rows = []
    ls = problem.loops
    for k, (loop, om, gain, point) in enumerate(zip(ls.loops, ls.omegas, ls.gains, points)):
        row: dict = {"index": k, **point}
        for label, des in designs.items():
            figures, sigma = loop_figures(loop.with_controller(des), om, gain)
            row.update({f"{label}.{name.split('.', 1)[1]}": v for name, v in figures.items()})
            row[f"_sigma.{label}"] = next(iter(sigma.values()))
        rows.append(row)
    return rows


def nominal_gnd(loop, gain: float, designs: dict[str, ControllerDesign], speeds_hz: list[float], out: Path) -> dict:
    """The generalized Nyquist diagram (numerical ranges with 10 % sensor error, Lantto 1999
    Fig 22/29) of the nominal loop (the run without the set's values) with each design, at each
    speed: {label: {speed key: (picture, robustly stable)}}; ``analyze``'s computation."""
    from ..amb.analysis import analysis_plots as ap
    from ..amb.analysis.analyze import analyze

    found: dict[str, dict] = {}
    for label, des in designs.items():
        res = analyze(loop.with_controller(des), speeds_hz, gain=gain)
        found[label] = {
            k: (ap.nyquist(res, k, out / f"gnd_{label}_{k}Hz.png"), r["robustly_stable"])
            for k, r in res["speeds"].items()
        }
    return found


def summary(rows: list[dict], label: str) -> dict[str, dict]:
    """Per speed [Hz]: zone counts, worst sigma(S) peak and its frequency, the gain range every
    point has (the largest low end, the smallest high end), unstable points."""
    out: dict[str, dict] = {}
    for speed in sorted({r[f"{label}.speed_Hz"] for r in rows}):
        sel = [r for r in rows if r[f"{label}.speed_Hz"] == speed]
        stable = [r for r in sel if r[f"{label}.stable"]]
        worst = max(stable, key=lambda r: r[f"{label}.S_peak"]) if stable else None
        out[f"{speed:g}"] = {
            "points": len(sel),
            "zones": {z: sum(1 for r in sel if r[f"{label}.zone"] == z) for z in ZONES},
            "worst_peak": worst[f"{label}.S_peak"] if worst else math.nan,
            "worst_peak_hz": worst[f"{label}.S_peak_Hz"] if worst else math.nan,
            "worst_point": worst["index"] if worst else None,
            # over the stable points (an unstable point has no gain range around 1)
            "gain_low": max((r[f"{label}.gain_min"] for r in stable), default=math.nan),
            "gain_high": min((r[f"{label}.gain_max"] for r in stable), default=math.nan),
        }
    return out


def envelope_picture(rows: list[dict], labels: dict[str, str], out: Path) -> Path:
    """sigma_max(S) over frequency per speed: the envelope over the stable points of each design
    (the tuned design's points faint), with the ISO 14839-3 zone limits."""
    plt = _plt()

    first = next(iter(labels))
    speeds = sorted({r[f"{first}.speed_Hz"] for r in rows})
    fig, axes = plt.subplots(1, len(speeds), figsize=(6.2 * len(speeds), 4.6), squeeze=False)
    colours = ("tab:grey", "tab:blue")
    for ax, speed in zip(axes[0], speeds):
        for (label, title), colour in zip(labels.items(), colours):
            curves = np.array(
                [r[f"_sigma.{label}"] for r in rows if r[f"{label}.speed_Hz"] == speed and r[f"{label}.stable"]]
            )
            if not curves.size:
                continue
            db = 20 * np.log10(curves)
            if label != first:
                for c in db:
                    ax.semilogx(FREQUENCIES, c, c=colour, alpha=0.08, lw=0.6)
            ax.semilogx(
                FREQUENCIES, db.max(axis=0), c=colour, lw=1.8, label=f"{title}: envelope of {len(curves)} stable points"
            )
        zone_lines(ax, FREQUENCIES[0], db=True)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("sigma_max(S) [dB]")
        ax.set_title(f"output sensitivity over the set at {speed:g} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    return save_picture(fig, out, 110)


def tradeoff_picture(levels: list[tuple[float, float | None]], out: Path) -> Path:
    """The best worst-case sigma(S) peak against the gain range [1/r, r] asked at every point."""
    plt = _plt()

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ok = [(r, v) for r, v in levels if v is not None]
    if ok:
        ax.plot([r for r, _ in ok], [v for _, v in ok], "o-", c="tab:blue", label="best found")
    for r, v in levels:
        if v is None:
            ax.axvline(r, c="tab:grey", ls=":", label=f"no feasible design at r = {r:g}")
    zone_lines(ax, ax.get_xlim()[0], db=False)
    ax.set_xlabel("upper end r of the gain range asked at every point (stable for loop gains 1/r .. r)")
    ax.set_ylabel("worst-case sigma_max(S) peak over the set")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save_picture(fig, out, 110)


def hammer_picture(recordings: dict[str, Path], out: Path, title: str) -> Path | None:
    """The recorded outputs of one point, one panel per design (the same axes)."""
    plt = _plt()

    found = {label: read_signals(p) for label, p in recordings.items() if p.is_file()}
    if not found:
        return None
    fig, axes = plt.subplots(1, len(found), figsize=(6.2 * len(found), 4.2), squeeze=False, sharey=True)
    for ax, (label, signals) in zip(axes[0], found.items()):
        for topic, fields in signals.items():
            t = fields.get("t")
            if t is None:
                continue
            for name, v in fields.items():
                if name != "t" and not name.startswith("sat_"):
                    ax.plot(t, 1e6 * np.asarray(v, float), lw=0.9, label=f"{topic}.{name}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("displacement [um]")
        ax.set_title(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle(title, fontsize=10)
    return save_picture(fig, out, 110)


def _num(v, fmt: str = ".3f") -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def markdown(ctx: dict) -> str:
    """The report's text (``ctx``: what :func:`..execute.tune` gathered)."""
    tune, labels = ctx["tune"], ctx["labels"]
    lines = [f"# Tuning of {ctx['start_name']} over the set: {tune.doc.description or tune.file.name}", ""]
    lines += [
        f"Tune file `{tune.file}`, base run `{tune.run}`; {len(tune.points)} points"
        + (" (the quick set and search)" if tune.quick else "")
        + f"; goal {', '.join(f'{w:g} x {m}' for m, w in tune.doc.goal.items())}; constraints "
        + (", ".join(f"{k} {v}" for k, v in tune.doc.constraints.model_dump(exclude_none=True).items()) or "stability")
        + ".",
        "",
        f"**Result**: {ctx['verdict']}",
        "",
        "## The set, before and after",
        "",
        "| speed [Hz] | design | A | B | C | D | unstable | worst sigma(S) | at [Hz] | gain range every stable point has |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, title in labels.items():
        for speed, s in ctx["summaries"][label].items():
            z = s["zones"]
            lines.append(
                f"| {speed} | {title} | {z['A']} | {z['B']} | {z['C']} | {z['D']} | {z['unstable']} | "
                f"{_num(s['worst_peak'])} | {_num(s['worst_peak_hz'], '.1f')} | {_num(s['gain_low'], '.3f')} - {_num(s['gain_high'], '.3f')} |"
            )
    lines += ["", "![sensitivity envelopes](envelope.png)", ""]
    if ctx.get("gnd"):
        lines += [
            "The generalized Nyquist diagram of the nominal loop (10 % sensor error; robustly stable: the",
            "numerical ranges clear of the forbidden region at every frequency):",
            "",
            "| design | " + " | ".join(f"{k} Hz" for k in next(iter(ctx["gnd"].values()))) + " |",
            "|---|" + "---|" * len(next(iter(ctx["gnd"].values()))),
        ]
        for label, per in ctx["gnd"].items():
            cells = [
                f"[{'robustly stable' if ok else 'touches the forbidden region'}]({pic.name})"
                for pic, ok in per.values()
            ]
            lines.append(f"| {labels[label]} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## The tuned parameters", ""]
    lines += ["| parameter | start | tuned | bounds | scale |", "|---|---|---|---|---|"]
    for name, t in tune.doc.tunables.items():
        lines.append(
            f"| `{name}` | {ctx['start_values'][name]:.6g} | {ctx['tuned_values'][name]:.6g} | {t.from_:g} .. {t.to:g} | {t.scale} |"
        )
    if ctx["tradeoff"]:
        lines += ["", "## Trade-off: the best worst-case sigma(S) against the gain range asked", ""]
        lines += [
            "| gain range at every point | best worst-case sigma(S) on the search grid | evaluations |",
            "|---|---|---|",
        ]
        for lo, hi, v, n in ctx["tradeoff"]:
            lines.append(f"| {lo:.3g} - {hi:g} | {_num(v)} | {n} |")
        lines += ["", "![trade-off](tradeoff.png)"]
    lines += ["", "## Verification by co-simulation", ""]
    if ctx["verification"]:
        lines += [
            f"Every point of the set with {', '.join(f'`{k}` = {v}' for k, v in tune.doc.verify.parameters.items()) or 'the base run'}:",
            "",
        ]
        lines += ["| design | ok | limit cycle | diverged | failed | largest peak |", "|---|---|---|---|---|---|"]
        for label, res in ctx["verification"].items():
            st = res["status"]
            lines.append(
                f"| {labels[label]} | {st.get('ok', 0)} | {st.get('limit_cycle', 0)} | {st.get('diverged', 0)} | "
                f"{st.get('failed', 0)} | {_num(res['largest_peak'] * 1e6 if res['largest_peak'] else None, '.1f')} um |"
            )
        lines += ["", "Every point's verdict and peaks: `points.csv` (and each sweep's folder)."]
        if ctx.get("hammer"):
            lines += ["", f"![the first point of the set, co-simulated]({ctx['hammer'].name})"]
    else:
        lines.append("Not run (`--no-verify`).")
    c = ctx["cost"]
    per = c["seconds"] / c["evaluations"] if c["evaluations"] else 0.0
    lines += [
        "",
        "## Cost",
        "",
        f"This run of the command: {c['evaluations']} candidates evaluated"
        + (f" ({per:.2f} s of wall time each over the workers)" if c["evaluations"] else "")
        + f", {c['replayed']} replayed from the journal (which holds {ctx['journal_rows']}); {ctx['wall']:.0f} s "
        "in all (the set's loops, the search, the figures, the co-simulations).",
        "",
        "Files: the tuned design `"
        + ctx["design_file"].name
        + "`, its FMU `"
        + ctx["fmu"].name
        + "`, the run `"
        + ctx["run_file"].name
        + "`; every candidate in `candidates.csv`.",
    ]
    return "\n".join(lines) + "\n"
