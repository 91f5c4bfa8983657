"""Plots of the validation runs (matplotlib, Agg backend), after the paper's Figs. 5-7, 13, 18."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rig_core.validation.linear import LinearStability
from rig_core.validation.runs import BrakingFigures, Trace


def write_plots(
    plot_dir: Path,
    *,
    variant: str,
    traces: dict[str, Trace],
    braking: BrakingFigures,
    linear: LinearStability,
) -> list[Path]:
    """Write one PNG per figure into ``plot_dir`` (created); returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plot_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def save(fig: object, name: str) -> None:
        p = plot_dir / f"{name}_{variant}.png"
        fig.savefig(p, dpi=100)  # type: ignore[attr-defined]
        plt.close(fig)
        paths.append(p)

    rd = traces["rundown"]
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(rd.time, rd.y_front * 1e3, lw=0.6, label="front")
    ax[0].plot(rd.time, rd.y_rear * 1e3, lw=0.6, label="rear")
    ax[0].set_ylabel("lateral [mm]")
    ax[0].legend()
    ax[1].plot(rd.time, rd.speed * 3.6)
    ax[1].set_ylabel("speed [km/h]")
    ax[1].set_xlabel("time [s]")
    fig.suptitle(f"critical speed run-down ({variant}), cf. [P] Fig. 13")
    save(fig, "rundown")
    names = [k for k in traces if k.startswith(("validation_", "lateral_"))]
    fig, axs = plt.subplots(len(names), 1, figsize=(8, 2 * len(names)), sharex=False)
    for a, k in zip(np.atleast_1d(axs), names, strict=True):
        tr = traces[k]
        a.plot(tr.time, tr.y_front * 1e3, lw=0.6, label="front")
        a.plot(tr.time, tr.y_rear * 1e3, lw=0.6, label="rear")
        a.set_title(k, fontsize=8)
        a.set_ylabel("mm")
    fig.tight_layout()
    save(fig, "validation_runs")
    bt = braking.trace
    fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    ax[0].plot(bt.time, bt.slip, lw=0.8)
    ax[0].plot(bt.time, bt.slip_reference[:, 0], "k--", lw=0.8)
    ax[0].set_ylabel("slip [-]")
    ax[1].plot(bt.time, bt.adhesion, lw=0.8)
    ax[1].set_ylabel("adhesion [-]")
    ax[1].set_xlabel("time [s]")
    fig.suptitle(f"braking case ({variant}), cf. [P] Fig. 18")
    save(fig, "braking")
    fig, ax = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    v = [m.speed * 3.6 for m in linear.modes]
    ax[0].plot(v, [m.real for m in linear.modes], "o-")
    ax[0].axhline(0.0, color="k", lw=0.5)
    ax[0].set_ylabel("Re(lambda) [1/s]")
    ax[1].plot(v, [m.frequency for m in linear.modes], "o-")
    ax[1].set_ylabel("frequency [Hz]")
    ax[1].set_xlabel("speed [km/h]")
    fig.suptitle(f"hunting mode, linear ({variant})")
    save(fig, "linear_stability")
    return paths
