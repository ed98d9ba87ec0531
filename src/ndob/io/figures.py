"""Figures in the style of the paper's Fig. 2 and Fig. 3, for any number of joints.

- `joint_positions_figure`: one panel per joint with the reference and each case's q(t)
  (the paper's Fig. 2: reference, without the observer, with it);
- `disturbance_figure`: one panel per joint with the true τ_d(t) and the estimate τ̂_d(t)
  (the paper's Fig. 3).

Both use the Agg backend (no display needed) and are written as PNG and SVG.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from ndob.io.files import OutputFolder
from ndob.models.base import JointKind, joint_units
from ndob.results import SimulationResult

STYLES = ("-", "--", "-.", ":")
#: A line of more samples than this is drawn from its min and max per bucket: the same
#: picture at print resolution (square-wave edges and peaks are kept), drawn ten times faster.
PLOT_POINTS = 2000


def decimated(t: Any, y: Any, points: int = PLOT_POINTS) -> tuple[Any, Any]:
    """(t, y) for plotting: y's min and max in each of `points` // 2 buckets, in order."""
    import numpy as np

    t, y = np.asarray(t), np.asarray(y)
    if t.size <= points:
        return t, y
    buckets = points // 2
    edges = np.linspace(0, t.size, buckets + 1).astype(int)
    arg_lo = np.array([a + np.argmin(y[a:b]) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    arg_hi = np.array([a + np.argmax(y[a:b]) for a, b in zip(edges[:-1], edges[1:], strict=True)])
    first = arg_lo <= arg_hi
    idx = np.empty(2 * buckets, dtype=int)
    idx[0::2] = np.where(first, arg_lo, arg_hi)
    idx[1::2] = np.where(first, arg_hi, arg_lo)
    return t[idx], y[idx]


def _grid(n: int) -> tuple[int, int]:
    cols = 1 if n == 1 else 2
    return math.ceil(n / cols), cols


def _units(result: SimulationResult, j: int) -> tuple[str, str]:
    return joint_units(JointKind(result.joint_kinds[j]))


def _hide_spare(axes: Any, n: int, rows: int, cols: int) -> None:
    """Hide unused panels; the panel above a hidden one gets the time axis labels."""
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
        if k >= cols:
            above = axes[k // cols - 1][k % cols]
            above.xaxis.set_tick_params(labelbottom=True)
            above.set_xlabel("time [s]")


def joint_positions_figure(
    results: Mapping[str, SimulationResult], labels: Mapping[str, str] | None = None
) -> Figure:
    """q_d and q of each case per joint (Fig. 2)."""
    first = next(iter(results.values()))
    rows, cols = _grid(first.n_joints)
    fig, axes = plt.subplots(
        rows, cols, figsize=(5.2 * cols, 2.6 * rows), sharex=True, squeeze=False
    )
    for j in range(first.n_joints):
        ax = axes[j // cols][j % cols]
        ax.plot(*decimated(first.t, first.q_d[:, j]), color="black", lw=1.0, label="reference")
        for i, (name, res) in enumerate(results.items()):
            ax.plot(
                *decimated(res.t, res.q[:, j]),
                ls=STYLES[i % len(STYLES)],
                lw=1.2,
                label=(labels or {}).get(name, name),
            )
        unit = _units(first, j)[0]
        ax.set_ylabel(f"{first.joint_names[j]} [{unit}]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _hide_spare(axes, first.n_joints, rows, cols)
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle("Joint positions")
    fig.tight_layout()
    return fig


def disturbance_figure(result: SimulationResult, title: str = "Disturbance tracking") -> Figure:
    """True τ_d and estimated τ̂_d per joint (Fig. 3)."""
    rows, cols = _grid(result.n_joints)
    fig, axes = plt.subplots(
        rows, cols, figsize=(5.2 * cols, 2.6 * rows), sharex=True, squeeze=False
    )
    for j in range(result.n_joints):
        ax = axes[j // cols][j % cols]
        ax.plot(
            *decimated(result.t, result.tau_d[:, j]), color="black", lw=1.0, label="true $\\tau_d$"
        )
        ax.plot(
            *decimated(result.t, result.tau_hat[:, j]),
            ls="--",
            lw=1.2,
            label="estimate $\\hat\\tau_d$",
        )
        unit = _units(result, j)[1]
        ax.set_ylabel(f"{result.joint_names[j]} [{unit}]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _hide_spare(axes, result.n_joints, rows, cols)
    axes[0][0].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


#: What `save_figure` writes by default: a raster to look at, a vector to print.
FIGURE_FORMATS = ("png", "svg")


def save_figure(
    fig: Figure,
    directory: str | Path | OutputFolder,
    stem: str,
    formats: tuple[str, ...] = FIGURE_FORMATS,
    dpi: int = 130,
) -> list[Path]:
    """Write `<stem>.<format>` for each format (atomically), close the figure, return paths."""
    out = OutputFolder.create(directory)
    paths = []
    try:
        for fmt in formats:
            with out.atomic(f"{stem}.{fmt}") as handle:
                fig.savefig(handle, format=fmt, dpi=dpi)
            paths.append(out.file(f"{stem}.{fmt}"))
    finally:
        plt.close(fig)
    return paths
