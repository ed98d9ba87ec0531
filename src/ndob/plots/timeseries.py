"""Time series of closed-loop runs: q and q_d, τ_d and τ̂_d per joint.

- `draw_positions(ax, results, j)`: the reference and each case's q_j(t), one panel;
- `draw_disturbance(ax, result, j)`: the true τ_d,j(t) and the estimate τ̂_d,j(t), one panel;
- `simulation_figure`: both, one row per joint (`SimulationResult.plot`);
- `joint_positions_figure`, `disturbance_figure`: the paper's Fig. 2 and Fig. 3 for any
  number of joints (the study's report).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from ndob.errors import ConfigError
from ndob.plots.common import STYLES, decimated, joint_grid, new_figure, select_joints, units_of

if TYPE_CHECKING:
    from ndob.results import SimulationResult

#: What `simulation_figure` can draw, one column each.
PANELS = ("position", "disturbance")


def draw_positions(
    ax: Any,
    results: Mapping[str, SimulationResult],
    j: int,
    labels: Mapping[str, str] | None = None,
) -> None:
    """q_d,j(t) of the first result (black) and q_j(t) of each, labelled by name or `labels`."""
    first = next(iter(results.values()))
    ax.plot(*decimated(first.t, first.q_d[:, j]), color="black", lw=1.0, label="reference $q_d$")
    for i, (name, res) in enumerate(results.items()):
        ax.plot(
            *decimated(res.t, res.q[:, j]),
            ls=STYLES[i % len(STYLES)],
            lw=1.2,
            label=(labels or {}).get(name, name),
        )
    ax.set_ylabel(f"{first.joint_names[j]} [{units_of(first.joint_kinds[j])[0]}]")
    ax.grid(alpha=0.3)


def draw_disturbance(ax: Any, result: SimulationResult, j: int) -> None:
    """τ_d,j(t) (black) and τ̂_d,j(t) (dashed)."""
    ax.plot(*decimated(result.t, result.tau_d[:, j]), color="black", lw=1.0, label="true $\\tau_d$")
    ax.plot(
        *decimated(result.t, result.tau_hat[:, j]), ls="--", lw=1.2, label="estimate $\\hat\\tau_d$"
    )
    ax.set_ylabel(f"{result.joint_names[j]} [{units_of(result.joint_kinds[j])[1]}]")
    ax.grid(alpha=0.3)


def has_observer(result: SimulationResult) -> bool:
    """Whether an observer ran (the run's metadata names its class; `NoObserver` is none)."""
    return result.metadata.get("observer") not in (None, "NoObserver")


def simulation_figure(
    result: SimulationResult,
    joints: Sequence[int | str] | None = None,
    show: Sequence[str] | None = None,
    fig: Figure | None = None,
) -> tuple[Figure, np.ndarray]:
    """One row per joint: q and q_d, then τ_d and τ̂_d (when an observer ran); `show` picks
    the columns among `PANELS`. Returns (figure, axes of shape (joints, columns))."""
    rows = select_joints(result.joint_names, joints)
    if show is None:
        show = PANELS if has_observer(result) else ("position",)
    if isinstance(show, str):
        show = (show,)
    for name in show:
        if name not in PANELS:
            raise ConfigError(f"show: {name!r} is not a panel; choose among {', '.join(PANELS)}")
    if not show:
        raise ConfigError(f"show is empty; choose among {', '.join(PANELS)}")
    if "disturbance" in show and not has_observer(result):
        raise ConfigError(
            "show: 'disturbance' draws τ̂_d, but no observer ran in this result "
            f"(metadata observer: {result.metadata.get('observer')!r}); show 'position' only"
        )
    fig = new_figure(fig, 5.2 * len(show), 2.3 * len(rows) + 0.5)
    axes = fig.subplots(len(rows), len(show), sharex=True, squeeze=False)
    for r, j in enumerate(rows):
        for c, name in enumerate(show):
            if name == "position":
                draw_positions(axes[r, c], {"q": result}, j)
            else:
                draw_disturbance(axes[r, c], result, j)
    titles = {"position": "joint position", "disturbance": "disturbance and its estimate"}
    for c, name in enumerate(show):
        axes[0, c].set_title(titles[name], fontsize=10)
        axes[0, c].legend(fontsize=7, loc="best")
        axes[-1, c].set_xlabel("time [s]")
    fig.tight_layout()
    return fig, axes


def joint_positions_figure(
    results: Mapping[str, SimulationResult], labels: Mapping[str, str] | None = None
) -> Figure:
    """q_d and q of each case per joint (Fig. 2)."""
    first = next(iter(results.values()))
    fig, axes = joint_grid(None, first.n_joints)
    for j, ax in enumerate(axes):
        draw_positions(ax, results, j, labels)
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle("Joint positions")
    fig.tight_layout()
    return fig


def disturbance_figure(result: SimulationResult, title: str = "Disturbance tracking") -> Figure:
    """True τ_d and estimated τ̂_d per joint (Fig. 3)."""
    fig, axes = joint_grid(None, result.n_joints)
    for j, ax in enumerate(axes):
        draw_disturbance(ax, result, j)
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
