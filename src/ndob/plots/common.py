"""What every figure of `ndob.plots` shares: decimation of long lines, the panel grid, joint
selection and labels."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ndob.errors import ConfigError
from ndob.units import joint_units

#: A line of more samples than this is drawn from its min and max per bucket: the same
#: picture at print resolution (square-wave edges and peaks are kept), drawn ten times faster.
PLOT_POINTS = 2000
#: Line styles of successive cases on one panel.
STYLES = ("-", "--", "-.", ":")


def decimated(t: Any, y: Any, points: int = PLOT_POINTS) -> tuple[Any, Any]:
    """(t, y) for plotting: y's min and max in each of `points` // 2 buckets, in order."""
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


def select_joints(names: Sequence[str], joints: Sequence[int | str] | None) -> list[int]:
    """Indices of `joints` (0-based indices or names) among `names`; all when None."""
    if joints is None:
        return list(range(len(names)))
    if isinstance(joints, str | int):
        joints = [joints]
    out = []
    for joint in joints:
        if isinstance(joint, str):
            if joint not in names:
                raise ConfigError(
                    f"joints: no joint named {joint!r}; the joints are {', '.join(names)}"
                )
            out.append(list(names).index(joint))
        elif isinstance(joint, int | np.integer) and not isinstance(joint, bool):
            if not 0 <= joint < len(names):
                raise ConfigError(
                    f"joints: index {joint} is not in 0..{len(names) - 1} "
                    f"(the joints are {', '.join(names)})"
                )
            out.append(int(joint))
        else:
            raise ConfigError(f"joints: give joint names or 0-based indices, got {joint!r:.40}")
    if not out:
        raise ConfigError("joints: the selection is empty; give at least one joint")
    return out


def units_of(kind: str) -> tuple[str, str]:
    """(position unit, generalised-force unit) of a joint kind ("revolute", "prismatic")."""
    return joint_units(kind)


def new_figure(fig: Figure | None, width: float, height: float) -> Figure:
    """`fig` when given (it must have no axes yet: the panels are laid out here), else a new
    figure of that size."""
    if fig is None:
        return plt.figure(figsize=(width, height))
    if not isinstance(fig, Figure):
        raise ConfigError(f"fig must be a matplotlib Figure, got {fig!r:.60}")
    if fig.axes:
        raise ConfigError(
            "fig already has axes; pass an empty figure (plt.figure()) or none, the panels "
            "are laid out by plot()"
        )
    return fig


def joint_grid(
    fig: Figure | None,
    n: int,
    xlabel: str = "time [s]",
    width: float = 5.2,
    height: float = 2.6,
    sharex: bool = True,
) -> tuple[Figure, list[Any]]:
    """n panels in two columns (one for a single panel), the spare ones hidden, `xlabel` at
    the bottom of each column. Returns (figure, the n panels)."""
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    fig = new_figure(fig, width * cols, height * rows)
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    flat = [ax for row in axes for ax in row]
    for k in range(n, rows * cols):
        flat[k].set_visible(False)
    for k in range(n):
        if k + cols >= n:  # the lowest panel of its column
            flat[k].xaxis.set_tick_params(labelbottom=True)
            flat[k].set_xlabel(xlabel)
    return fig, flat[:n]
