"""Figures of a comparison, read from its summary and trade-off tables.

- `draw_bars(ax, rows, metric, observers, cases)`: one panel: the mean of `metric` per case
  (groups) and observer (bars), error bars the 95 % confidence interval over seeds;
- `metric_figure`: one panel per law at one noise level (`ComparisonResult.plot`, the
  report's `figures/metric_<name>.png`);
- `tradeoff_figure`: estimation delay against noise amplification as the bandwidth is swept,
  one curve per observer, both axes logarithmic (`figures/tradeoff.png`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ndob.compare.metrics import METRICS, UNITS
from ndob.errors import ConfigError
from ndob.plots.common import new_figure
from ndob.plots.histograms import log_ticks


def draw_bars(
    ax: Any, rows: pd.DataFrame, metric: str, observers: Sequence[str], cases: Sequence[str]
) -> None:
    """Bars of `{metric}_mean` with `{metric}_ci95` error bars, grouped by case (summary
    rows of one law and noise level); an observer missing on a case has no bar there."""
    import matplotlib.pyplot as plt

    colours = plt.get_cmap("tab10" if len(observers) <= 10 else "tab20")
    width = 0.8 / max(1, len(observers))
    for k, observer in enumerate(observers):
        part = rows[rows["observer"] == observer].set_index("disturbance").reindex(list(cases))
        x = np.arange(len(cases)) + (k - (len(observers) - 1) / 2) * width
        ax.bar(
            x,
            part[f"{metric}_mean"].to_numpy(dtype=float),
            width,
            yerr=part[f"{metric}_ci95"].to_numpy(dtype=float),
            capsize=1.5,
            color=colours(k),
            label=observer,
        )
    ax.set_xticks(np.arange(len(cases)), list(cases), rotation=15)
    ax.set_ylabel(f"{metric} [{UNITS[metric]}]")
    ax.grid(alpha=0.3, axis="y")


def metric_figure(
    summary: pd.DataFrame,
    metric: str,
    noise: float,
    cases: Sequence[str],
    fig: Figure | None = None,
) -> tuple[Figure, np.ndarray]:
    """Bars of `metric` at noise level `noise`, one panel per law (rows of the summary of
    `ndob.compare.report.summarize`). Returns (figure, the panels as a 1-D array)."""
    if metric not in METRICS:
        raise ConfigError(f"metric: {metric!r} is not a comparison metric; choose among "
                          + ", ".join(METRICS))  # fmt: skip
    levels = sorted(set(summary["noise"]))
    if noise not in levels:
        raise ConfigError(
            f"noise: {noise:g} is not a noise level of this comparison; its levels are "
            + ", ".join(f"{v:g}" for v in levels)
        )
    main = summary[summary["noise"] == noise]
    laws = list(dict.fromkeys(main["law"]))
    observers = list(dict.fromkeys(main["observer"]))
    fig = new_figure(fig, min(16.0, 3.0 + 1.1 * len(cases)), 2.6 * len(laws) + 0.6)
    fig.set_layout_engine("constrained")  # keeps the legend beside the panels in view
    axes = fig.subplots(len(laws), 1, squeeze=False, sharex=True)[:, 0]
    for ax, law in zip(axes, laws, strict=True):
        draw_bars(ax, main[main["law"] == law], metric, observers, cases)
        ax.set_title(f"law {law}", fontsize=9)
    fig.suptitle(f"{metric}, noise × {noise:g}: mean and 95 % CI over seeds", fontsize=10)
    axes[0].legend(
        fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="observer", title_fontsize=8
    )
    return fig, axes


def tradeoff_figure(trade: pd.DataFrame, delay_case: str | None, noise_case: str | None) -> Figure:
    """Delay against τ̂ spread per observer as its bandwidth is swept (module docs)."""
    fig = new_figure(None, 5.5, 4.0)
    ax = fig.subplots()
    for observer, part in trade.groupby("observer", sort=False):
        part = part.sort_values("bandwidth")
        ok = np.isfinite(part["estimation_delay"]) & np.isfinite(part["noise_amplification"])
        if not ok.any() or observer == "none":
            continue
        ax.plot(part["estimation_delay"][ok], part["noise_amplification"][ok], "o-", label=observer)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ok = trade[(trade["observer"] != "none")]
    for axis, column in ((ax.xaxis, "estimation_delay"), (ax.yaxis, "noise_amplification")):
        values = ok[column].to_numpy(dtype=float)
        values = values[np.isfinite(values) & (values > 0)]
        if values.size:
            log_ticks(axis, float(values.min()), float(values.max()))
    ax.set_xlabel(f"estimation delay to 90 % on '{delay_case}' [s]")
    ax.set_ylabel(f"τ̂ spread on '{noise_case}' [N·m|N]")
    ax.set_title("bandwidth–noise trade-off (bandwidth grows to the left)", fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
