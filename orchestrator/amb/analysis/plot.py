"""Pictures of a run from its MCAP file: the Fig 31 view of a rotor run, a time-series panel per
instance for any other recording.

Fig 31 view (a recording with sensor displacements ``y_*``): sensor displacements [um] vs time;
control-current references and coil currents [A] (Lantto 1999, Fig 31 shows position and
reference current at the 1-end); coil voltages [V]; and the 1-end orbit (y_1y vs y_1x) [um].
Otherwise one panel per logged instance with its outputs vs time, in the units of the recording.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...engine.errors import UserError
from ...engine.readback.readback import info, read_signals

#: at most this many signals are drawn in one instance's panel (the rest are named in its title)
PANEL_SIGNALS = 12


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
        return _plot_instances(mcap, signals, out)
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


def _plot_instances(mcap: Path, signals: dict, out: Path) -> Path:
    """One time-series panel per logged instance (its outputs in the recording's units)."""
    import matplotlib.pyplot as plt

    topics = {t: s for t, s in signals.items() if any(k != "t" for k in s)}
    if not topics:
        raise UserError(f"{mcap}: no signals logged; nothing to plot")
    channels = info(mcap)["channels"]
    fig, axes = plt.subplots(len(topics), 1, figsize=(12, 2.8 * len(topics)), squeeze=False, constrained_layout=True)
    for ax, (topic, s) in zip(axes[:, 0], topics.items()):
        names = [k for k in s if k != "t"]
        units = {k: _unit(channels.get(topic, {}).get("signals", {}).get(k, "")) for k in names}
        for k in names[:PANEL_SIGNALS]:
            ax.plot(s["t"], s[k], lw=1, label=f"{k} [{units[k]}]" if units[k] else k)
        more = f" (+{len(names) - PANEL_SIGNALS} more not drawn)" if len(names) > PANEL_SIGNALS else ""
        ax.set(title=f"{topic}{more}", xlabel="t [s]")
        ax.legend(loc="upper right", fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    fig.suptitle(mcap.name)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _unit(description: str) -> str:
    """The unit of a signal from its description ``'... [unit]'`` ('' where none is given)."""
    if description.endswith("]") and "[" in description:
        return description.rsplit("[", 1)[1][:-1]
    return ""
