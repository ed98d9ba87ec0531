"""Figures of a replay: what each observer estimated over a measured log.

- `draw_torques(ax, result, j)`: the measured τ_j and each observer's τ̂_d,j over time;
- `draw_detection(ax, report, j, t0, color)`: an observer's ±θ_j (dashed) and the contacts
  it detected (shaded), for a joint it watches;
- `replay_figure`: one panel per joint, with the detections when given (`ReplayResult.plot`,
  the report's `torques.png`);
- `contacts_figure`: one panel per watched (observer, joint) (the report's `contacts.png`);
- `histogram_figure`: the distribution of τ̂_d per joint and observer.

Time is drawn from the log's first sample, t − t₀ (a log's own clock may be epoch seconds).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from ndob.errors import ConfigError
from ndob.plots.common import decimated, new_figure, select_joints, units_of

if TYPE_CHECKING:
    from ndob.logs.replay_detect import ContactReport
    from ndob.logs.replay_result import ReplayResult

TIME_LABEL = "t − t₀ [s]"


def torque_label(result: ReplayResult, j: int) -> str:
    """`q1 [N·m]`: the joint's name and its generalised-force unit."""
    return f"{result.joint_names[j]} [{units_of(result.joint_kinds[j])[1]}]"


def draw_torques(ax: Any, result: ReplayResult, j: int) -> dict[str, str]:
    """Measured τ_j (grey) and each τ̂_d,j; returns observer → its line's colour."""
    t = result.t - result.t[0]
    ax.plot(*decimated(t, result.tau[:, j]), color="0.6", lw=0.8, label="measured τ")
    colours = {}
    for name in result.observers:
        (line,) = ax.plot(*decimated(t, result.tau_hat[name][:, j]), lw=0.8, label=f"τ̂ {name}")
        colours[name] = line.get_color()
    ax.set_ylabel(torque_label(result, j))
    ax.grid(alpha=0.3)
    return colours


def draw_detection(ax: Any, report: ContactReport, j: int, t0: float, color: Any) -> None:
    """±θ of joint j (0-based; the report counts from 1) and the report's contacts."""
    theta = float(report.calibration.thresholds[report.joints.index(j + 1)])
    ax.axhline(theta, color=color, ls="--", lw=0.7)
    ax.axhline(-theta, color=color, ls="--", lw=0.7)
    for c in report.contacts:
        ax.axvspan(c.start - t0, max(c.end, c.start + 0.02) - t0, color="tab:red", alpha=0.25)


def _check_detection(result: ReplayResult, detection: Mapping[str, ContactReport]) -> None:
    for name in detection:
        if name not in result.tau_hat:
            raise ConfigError(
                f"detection: {name!r} is not an observer of this replay; its observers are "
                + ", ".join(result.observers)
            )


def replay_figure(
    result: ReplayResult,
    joints: Sequence[int | str] | None = None,
    detection: Mapping[str, ContactReport] | None = None,
    fig: Figure | None = None,
) -> tuple[Figure, np.ndarray]:
    """One panel per joint: measured τ and every τ̂_d; with `detection` (observer → its
    `ContactReport`), each watched joint's ±θ in the observer's colour and the contacts
    shaded. Returns (figure, the panels as a 1-D array)."""
    rows = select_joints(result.joint_names, joints)
    if detection:
        _check_detection(result, detection)
    fig = new_figure(fig, 9.0, 1.9 * len(rows) + 0.8)
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    t0 = float(result.t[0])
    for ax, j in zip(axes, rows, strict=True):
        colours = draw_torques(ax, result, j)
        for name, report in (detection or {}).items():
            if j + 1 in report.joints:
                draw_detection(ax, report, j, t0, colours[name])
    axes[0].legend(fontsize=7, loc="best", ncol=3)
    axes[-1].set_xlabel(TIME_LABEL)
    title = "Measured torque and each observer's τ̂_d"
    if detection:
        title += ": ±θ (dashed), detected contacts (shaded)"
    fig.suptitle(title)
    fig.tight_layout()
    return fig, axes


def contacts_figure(result: ReplayResult, detection: Mapping[str, ContactReport]) -> Figure:
    """One panel per watched (observer, joint): its τ̂_d, ±θ and the contacts."""
    _check_detection(result, detection)
    rows = [(name, j - 1) for name, rep in detection.items() for j in rep.joints]
    fig = new_figure(None, 9.0, 1.6 * len(rows) + 0.8)
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    t0 = float(result.t[0])
    for ax, (name, j) in zip(axes, rows, strict=True):
        ax.plot(*decimated(result.t - t0, result.tau_hat[name][:, j]), lw=0.8)
        draw_detection(ax, detection[name], j, t0, "k")
        ax.set_ylabel(f"{name}\n{torque_label(result, j)}", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(TIME_LABEL)
    fig.suptitle("τ̂_d of the watched joints, ±θ (dashed), detected contacts (shaded)")
    fig.tight_layout()
    return fig


def histogram_figure(result: ReplayResult) -> Figure:
    """The distribution of τ̂_d per joint, one outline per observer."""
    n = result.n_joints
    fig = new_figure(None, 7.0, 1.7 * n + 0.6)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        for name in result.observers:
            ax.hist(result.tau_hat[name][:, j], bins=80, histtype="step", label=name)
        ax.set_xlabel(f"τ̂_d of {torque_label(result, j)}", fontsize=8)
        ax.set_ylabel("samples", fontsize=8)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle("Distribution of τ̂_d per joint")
    fig.tight_layout()
    return fig
