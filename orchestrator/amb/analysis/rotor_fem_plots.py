"""Pictures of ``amb-cosim rotor-fem``: the shaft with its stations and mode shapes, the Campbell
diagram of the free-free rotor."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ....components.fem.model import HZ, ModalRotor, RotorFem
from .analysis_plots import _plt, _save

MARKERS = {"bearing": ("s", "tab:red"), "sensor": ("^", "tab:blue"), "unbalance": ("o", "tab:green")}


def shaft_picture(fem: RotorFem, modal: ModalRotor, out: Path) -> Path:
    """Top: the shaft outline (section diameters), disks and stations; bottom: the mode shapes
    (nodal displacements of the retained modes, bending scaled to 1)."""
    plt = _plt()
    sh = fem.shaft
    z = sh.nodes
    fig, ax = plt.subplots(
        2, 1, figsize=(10, 7), sharex=True, constrained_layout=True, gridspec_kw={"height_ratios": [1, 1.4]}
    )
    for k, (e, d) in enumerate(zip(sh.elements, sh.outer_diameters)):
        ax[0].fill_between([z[k], z[k + 1]], -d / 2, d / 2, color="0.75", ec="0.4", lw=0.5)
        if e.inner_diameter > 0:
            ax[0].fill_between([z[k], z[k + 1]], -e.inner_diameter / 2, e.inner_diameter / 2, color="white")
    top = max(sh.outer_diameters) / 2
    for dsk in sh.disks:
        zc = z[dsk.node] + dsk.offset
        ax[0].plot([zc, zc], [-1.4 * top, 1.4 * top], c="k", lw=3, alpha=0.6)
        ax[0].annotate(f"{dsk.mass:g} kg", (zc, 1.45 * top), ha="center", fontsize=7)
    for kind, (m, c) in MARKERS.items():
        st = sh.stations_of(kind)
        if st:
            ax[0].scatter(
                [z[s.node] for s in st],
                [-1.7 * top] * len(st),
                marker=m,
                c=c,
                s=50,
                label=f"{kind} " + ", ".join(s.name for s in st),
            )
    ax[0].axvline(sh.centre_of_mass(), ls=":", c="k", lw=1, label="centre of mass")
    ax[0].set(ylabel="radius [m]", title=f"shaft: {len(sh.elements)} elements, {sh.mass():.4g} kg")
    ax[0].legend(fontsize=7, loc="upper right", ncol=2)
    for k, name in enumerate(modal.names):
        w = modal.shapes[0::2, k]
        if k >= 2:
            label = f"{name}: {np.sqrt(modal.K[k] / modal.M[k]) / HZ:.1f} Hz"
        else:
            w = w / np.max(np.abs(w))
            label = f"{name} (rigid)"
        ax[1].plot(z, w, lw=1.6 if k >= 2 else 0.8, ls="-" if k >= 2 else "--", label=label)
    for kind, (_marker, c) in MARKERS.items():
        for s in sh.stations_of(kind):
            ax[1].axvline(z[s.node], c=c, lw=0.6, alpha=0.5)
    ax[1].axhline(0, c="k", lw=0.5)
    ax[1].set(xlabel="axial position from the 1-end [m]", ylabel="mode shape (free-free, at rest)")
    ax[1].legend(fontsize=8)
    return _save(fig, ax, out)


def campbell_picture(
    whirl: Callable[[float], list[dict]], modal: ModalRotor, top_hz: float, out: Path, critical: list[float]
) -> Path:
    """Forward and backward whirl frequencies of the free-free FEM over speed 0..``top_hz``
    (``whirl(omega [rad/s])``: the whirl table at that speed, one row per mode of ``modal``), the
    synchronous line and the unsupported critical speeds."""
    plt = _plt()
    speeds = np.linspace(0.0, top_hz, 41)
    tables = [whirl(HZ * s) for s in speeds]
    fig, ax = plt.subplots(figsize=(8, 6), constrained_layout=True)
    for k, name in enumerate(modal.names):
        if k == 0 or name.startswith("residual"):  # the translation's zeros; residual modes are no modes
            continue
        fw = [t[k]["forward_Hz"] for t in tables]
        bw = [None if t[k]["backward_Hz"] is None else -t[k]["backward_Hz"] for t in tables]
        (line,) = ax.plot(speeds, [np.nan if v is None else v for v in fw], lw=1.6, label=f"{name} forward")
        ax.plot(
            speeds,
            [np.nan if v is None else v for v in bw],
            lw=1.2,
            ls="--",
            c=line.get_color(),
            label=f"{name} backward",
        )
    ax.plot(speeds, speeds, c="k", lw=0.8, label="synchronous (1x)")
    for c in critical:
        if c <= top_hz:
            ax.plot([c], [c], "ro")
            ax.annotate(f"{c:.0f} Hz", (c, c), textcoords="offset points", xytext=(6, -12), fontsize=8, color="r")
    ax.set(
        xlabel="speed [Hz]",
        ylabel="whirl frequency [Hz]",
        title="Campbell diagram, free-free rotor (FEM, lowest 40 modes)",
    )
    ax.legend(fontsize=8)
    return _save(fig, ax, out)
