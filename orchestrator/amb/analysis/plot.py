"""Pictures of a run from its MCAP file: the Fig 31 view of a hammer run.

Panels: sensor displacements [um] vs time; control-current references and coil currents [A]
(Fig 31 shows position and reference current at the 1-end); coil voltages [V]; and the 1-end
orbit (y_1y vs y_1x) [um].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...engine.errors import UserError
from ...engine.readback.readback import read_signals


def _find(signals: dict, prefix: str) -> tuple[str, dict] | None:
    for topic, sig in signals.items():
        if any(k.startswith(prefix) for k in sig):
            return topic, sig
    return None


def plot_run(mcap: Path | str, out: Path | str | None = None) -> Path:
    """Write a PNG of the run in ``mcap``; returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mcap = Path(mcap)
    signals = read_signals(mcap)
    out = Path(out) if out else mcap.with_suffix(".png")
    rot = _find(signals, "y_")
    act = _find(signals, "i_up_")
    ref = _find(signals, "i_ref_")
    if rot is None:
        raise UserError(f"{mcap}: no sensor displacement signals (y_*) logged; nothing to plot")
    fig, ax = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    topic, s = rot
    t = s["t"]
    for k in ("y_1x", "y_2x", "y_1y", "y_2y"):
        if k in s:
            ax[0, 0].plot(t * 1e3, s[k] * 1e6, label=k)
    ax[0, 0].set(title=f"sensor displacements ({topic})", xlabel="t [ms]", ylabel="displacement [um]")
    ax[0, 0].legend(loc="upper right", fontsize=8)
    ax[0, 0].grid(alpha=0.3)
    if act is not None:
        atopic, a = act
        ta = a["t"]
        for k in ("1x", "2x", "1y", "2y"):
            if f"i_up_{k}" in a:
                ax[0, 1].plot(ta * 1e3, a[f"i_up_{k}"], label=f"i_up_{k}")
                ax[0, 1].plot(ta * 1e3, a[f"i_dn_{k}"], "--", label=f"i_dn_{k}")
            if f"V_up_{k}" in a:
                ax[1, 0].plot(ta * 1e3, a[f"V_up_{k}"], label=f"V_up_{k}")
                ax[1, 0].plot(ta * 1e3, a[f"V_dn_{k}"], "--", label=f"V_dn_{k}")
        if ref is not None:
            for k in ("1x", "2x"):
                if f"i_ref_{k}" in ref[1]:
                    ax[0, 1].plot(ref[1]["t"] * 1e3, ref[1][f"i_ref_{k}"], ":", lw=1.5, label=f"i_ref_{k}")
        ax[0, 1].set(title="control-current references and coil currents", xlabel="t [ms]", ylabel="current [A]")
        ax[1, 0].set(title=f"coil voltages ({atopic})", xlabel="t [ms]", ylabel="voltage [V]")
        for a_ in (ax[0, 1], ax[1, 0]):
            a_.legend(loc="upper right", fontsize=7, ncol=2)
            a_.grid(alpha=0.3)
    else:
        for a_ in (ax[0, 1], ax[1, 0]):
            a_.text(0.5, 0.5, "no actuator signals logged", ha="center", transform=a_.transAxes)
    if "y_1x" in s and "y_1y" in s:
        ax[1, 1].plot(s["y_1x"] * 1e6, s["y_1y"] * 1e6, lw=0.8)
        lim = max(np.max(np.abs(s["y_1x"])), np.max(np.abs(s["y_1y"])), 1e-9) * 1e6 * 1.1
        ax[1, 1].set(xlim=(-lim, lim), ylim=(-lim, lim), aspect="equal")
    ax[1, 1].set(title="1-end orbit", xlabel="y_1x [um]", ylabel="y_1y [um]")
    ax[1, 1].grid(alpha=0.3)
    fig.suptitle(mcap.name)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
