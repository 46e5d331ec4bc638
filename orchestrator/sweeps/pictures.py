"""The pictures of a sweep: the stability map (each point coloured by its verdict) and the
worst-case envelope of the sensitivity over the points.

Recovered (``ok``) green, ``limit_cycle`` orange, ``diverged`` red, ``failed`` grey (a sweep over one parameter: its
verdicts over the largest peak displacement of each point); where one axis is the loop gain
(``controller.gain``) and the base run's loop can be analysed, the analysis' gain range at zero
speed (the linear stability boundary, :func:`components.analysis.margins.gain_range`) is drawn
over it as dashed lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...components.analysis.margins import ISO_14839_3
from .analysis import FREQUENCIES

COLOURS = {"ok": "tab:green", "limit_cycle": "tab:orange", "diverged": "tab:red", "failed": "tab:grey"}
GAIN = "controller.gain"


PEAK = "largest peak"


def axes_of(names: list[str], rows: list[dict]) -> tuple[str, str] | None:
    """(x, y) of the map: the two swept names that take more than one value; with one, that name
    and the largest of the point's ``peak.*`` figures (:data:`PEAK`, added to the rows); else None."""
    varied = [n for n in names if len({r.get(n) for r in rows}) > 1]
    if len(varied) == 2:
        return varied[0], varied[1]
    peaks = sorted({k for r in rows for k in r if k.startswith("peak.")})
    if len(varied) == 1 and peaks:
        for r in rows:
            vals = [r[k] for k in peaks if r.get(k) is not None]
            r[PEAK] = max(vals) if vals else None
        return varied[0], PEAK
    return None


def gain_boundary(run: Path, external_fmus: bool = False) -> tuple[float, float] | None:
    """The analysis' gain range of the base run's loop at zero speed, or None if it has no such loop
    (``external_fmus`` as in :func:`~amb_cosim.orchestrator.engine.run.load`)."""
    from ...components.analysis.margins import gain_range
    from ..amb.analysis.analyze import loop_from_run
    from ..engine.errors import UserError

    try:
        loop, _, _ = loop_from_run(run, external_fmus=external_fmus)
    except (UserError, ValueError, KeyError):
        return None
    return gain_range(loop, 0.0)


def stability_map(
    rows: list[dict], x: str, y: str, out: Path | str, title: str = "", boundary: tuple[float, float] | None = None
) -> Path:
    """Draw the verdicts of ``rows`` over (x, y) into the PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for status, colour in COLOURS.items():
        pts = [(r[x], r[y]) for r in rows if r["status"] == status and r.get(y) is not None]
        if pts:
            ax.scatter(*zip(*pts), s=60, c=colour, label=f"{status} ({len(pts)})", edgecolors="k", linewidths=0.5)
    if boundary is not None and GAIN in (x, y):
        draw = ax.axvline if x == GAIN else ax.axhline
        for g in boundary:
            draw(g, ls="--", c="k", lw=1)
        ax.plot([], [], ls="--", c="k", lw=1, label=f"linear stability: gain {boundary[0]:.3g}-{boundary[1]:.3g}")
    ax.set_xlabel(x)
    ax.set_ylabel(y + (" [m], over the logged points" if y == PEAK else ""))
    if y == PEAK:
        ax.set_yscale("log")
    ax.set_title(title or "stability map")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return save_picture(fig, out, 120)


def save_picture(fig, out: Path | str, dpi: int) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def zone_lines(ax, x: float, db: bool) -> None:
    """The ISO 14839-3 zone limits of sigma_max(S) as dashed lines (in dB with ``db``), labelled at ``x``."""
    for zone, limit in ISO_14839_3:
        y = 20 * np.log10(limit) if db else limit
        ax.axhline(y, ls="--", lw=1, c="tab:red")
        ax.text(x, y + (0.2 if db else 0.03), f"zone {zone} / {chr(ord(zone) + 1)}", fontsize=7, c="tab:red")


def envelope_picture(rows: list[dict], out: Path | str, title: str = "") -> Path:
    """The worst-case envelope of sigma_max(S(jw)) over the points (each point's curve faint) per
    speed, with the ISO 14839-3 zone limits."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speeds = sorted({k for r in rows for k in r.get("_sigma", {})}, key=lambda s: float(s[:-2]))
    fig, axes = plt.subplots(1, len(speeds), figsize=(6 * len(speeds), 4.5), squeeze=False)
    for ax, tag in zip(axes[0], speeds):
        curves = np.array([r["_sigma"][tag] for r in rows if tag in r.get("_sigma", {}) and r.get("analysis.stable")])
        if curves.size:
            db = 20 * np.log10(curves)
            for c in db:
                ax.semilogx(FREQUENCIES, c, c="tab:blue", alpha=0.15, lw=0.7)
            ax.semilogx(FREQUENCIES, db.max(axis=0), c="k", lw=1.8, label=f"envelope of {len(curves)} stable points")
        zone_lines(ax, FREQUENCIES[0], db=True)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("sigma_max(S) [dB]")
        ax.set_title(f"{title} at {tag[:-2]} Hz".strip())
        ax.grid(True, which="both", alpha=0.3)
        if curves.size:
            ax.legend(loc="lower right", fontsize=8)
    return save_picture(fig, out, 110)
