"""Figures of a sweep, read from its table and kept time series:

- `error_bands`: the spread of the tracking error |Δq_j(t)| across samples, per joint and
  case: the median, the 10–90 % band and the min–max envelope over time;
- `metric_histograms`: one panel per joint, one histogram per case, of a metric
  (log-spaced bins when the values are positive);
- `grid_heatmap`: for a design with two grid parameters, the mean over draws of the total
  of a metric at every grid point, one panel per case.

`write_figures` writes those that apply to `OUT/figures/*.png`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ndob.errors import NdobError
from ndob.io.figures import save_figure
from ndob.io.files import OutputFolder
from ndob.plots.common import joint_grid
from ndob.plots.histograms import metric_figure
from ndob.results import SimulationResult
from ndob.scenario.spec import Scenario
from ndob.sweep.design import Design
from ndob.sweep.summary import joint_columns, totals
from ndob.units import joint_units

#: Below this many kept runs per case, `write_figures` reruns samples for the bands.
MIN_BAND_RUNS = 5
#: How many samples are rerun (not kept) when too few series were kept.
RERUN_FOR_BANDS = 16


def _stack_errors(runs: Sequence[SimulationResult]) -> tuple[np.ndarray, np.ndarray]:
    """(t of the longest run, |Δq| as (runs, time, joints), NaN after a divergence)."""
    longest = max(runs, key=lambda r: r.t.size)
    out = np.full((len(runs), longest.t.size, longest.n_joints), np.nan)
    for k, run in enumerate(runs):
        out[k, : run.t.size] = np.abs(run.position_error)
    return longest.t, out


def error_bands(runs: Mapping[str, Sequence[SimulationResult]], title: str = "") -> Figure:
    """Median, 10–90 % band and min–max of |Δq_j(t)| across the runs of each case."""
    first = next(iter(runs.values()))[0]
    fig, axes = joint_grid(None, first.n_joints, sharex=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    positive = np.zeros(first.n_joints, dtype=bool)  # a log axis needs a value above 0
    for c, (case, case_runs) in enumerate(runs.items()):
        t, err = _stack_errors(case_runs)
        with np.errstate(invalid="ignore"):
            positive |= np.any(err > 0, axis=(0, 1))
        color = colors[c % len(colors)]
        with np.errstate(all="ignore"):
            lo, p10, med, p90, hi = np.nanpercentile(err, [0, 10, 50, 90, 100], axis=0)
        for j, ax in enumerate(axes):
            ax.fill_between(t, lo[:, j], hi[:, j], color=color, alpha=0.12, lw=0)
            ax.fill_between(t, p10[:, j], p90[:, j], color=color, alpha=0.3, lw=0)
            ax.plot(
                t, med[:, j], color=color, lw=1.0, label=f"{case} (median, n = {len(case_runs)})"
            )
    for j, ax in enumerate(axes):
        unit = joint_units(first.joint_kinds[j])[0]
        if positive[j]:  # a joint held exactly on its reference keeps a linear axis at 0
            ax.set_yscale("log")
        ax.set_ylabel(f"|Δ{first.joint_names[j]}| [{unit}]")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(title or "Tracking error across samples: median, 10–90 % band, min–max")
    fig.tight_layout()
    return fig


def metric_histograms(
    table: pd.DataFrame,
    metric: str = "steady_state_error",
    cases: Sequence[str] | None = None,
    joint_kinds: Sequence[str] | None = None,
) -> Figure:
    """Histograms of `metric` per joint, one per case; diverged and NaN rows left out
    (drawn by `ndob.plots.histograms`, as `BatchResult.plot` is). `joint_kinds` gives the
    axes their units."""
    columns = joint_columns(table, metric)
    names = [c[len(metric) + 1 :] for c in columns]
    cases = list(cases or pd.unique(table["case"]))
    ok = table[~table["diverged"].astype(bool)]
    values = {case: ok.loc[ok["case"] == case, columns].to_numpy(dtype=float) for case in cases}
    fig, _ = metric_figure(values, metric, names, joint_kinds)
    return fig


def grid_heatmap(table: pd.DataFrame, design: Design, metric: str = "steady_state_error") -> Figure:
    """Mean total of `metric` over the draws at each point of a two-parameter grid."""
    if len(design.grid) != 2 or any(len(a.columns()) != 1 for a in design.grid):
        raise ValueError("a heat map needs exactly two scalar grid parameters")
    (x_axis, y_axis) = design.grid
    data = table.assign(total=totals(table, metric).where(~table["diverged"].astype(bool)))
    cases = list(pd.unique(data["case"]))
    fig, axes = plt.subplots(1, len(cases), figsize=(4.6 * len(cases), 3.8), squeeze=False)
    means = {}
    for case in cases:
        rows = data[data["case"] == case]
        grid = rows.groupby([y_axis.path, x_axis.path])["total"].mean().unstack()
        grid = grid.reindex(index=list(y_axis.values), columns=list(x_axis.values))
        means[case] = grid.to_numpy(dtype=float)
    finite = np.concatenate([m[np.isfinite(m)] for m in means.values()])
    # One colour scale for every case, so that the panels compare.
    vmin, vmax = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    for case, ax in zip(cases, axes[0], strict=True):
        image = ax.imshow(
            means[case], origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax
        )
        ax.set_xticks(
            range(len(x_axis.values)),
            [f"{v:g}" if isinstance(v, float) else str(v) for v in x_axis.values],
        )
        ax.set_yticks(
            range(len(y_axis.values)),
            [f"{v:g}" if isinstance(v, float) else str(v) for v in y_axis.values],
        )
        ax.set_xlabel(x_axis.path)
        ax.set_ylabel(y_axis.path)
        ax.set_title(case)
        fig.colorbar(image, ax=ax, label=f"mean total {metric}")
    fig.tight_layout()
    return fig


def band_runs(
    out_dir: str | Path, scenario: Scenario, design: Design
) -> dict[str, list[SimulationResult]]:
    """Kept series, or, when fewer than `MIN_BAND_RUNS` per case, the first samples rerun."""
    from ndob.scenario.build import run_case
    from ndob.sweep.samples import sample_scenario
    from ndob.sweep.store import kept_timeseries

    kept = kept_timeseries(out_dir)
    if kept and min(len(v) for v in kept.values()) >= MIN_BAND_RUNS:
        return {case: kept[case] for case in design.cases if case in kept}
    runs: dict[str, list[SimulationResult]] = {case: [] for case in design.cases}
    for i in range(min(design.n_samples, RERUN_FOR_BANDS)):
        try:
            sc = sample_scenario(scenario, design, i)
        except NdobError:
            continue  # an invalid sample has rows with its error; it has no series to draw
        for case in design.cases:
            try:
                result = run_case(sc, case)
            except NdobError:
                continue
            if not result.diverged:
                runs[case].append(result)
    return {case: r for case, r in runs.items() if r}


def _joint_kinds(scenario: Scenario, design: Design) -> tuple[str, ...]:
    """The kinds of the nominal plant's joints (the sweep table names joints, not kinds)."""
    from ndob.scenario.build import build_case

    kinds = build_case(scenario, design.cases[0]).plant.model.joint_kinds
    return tuple(getattr(k, "value", k) for k in kinds)


def write_figures(
    out_dir: str | Path, table: pd.DataFrame, scenario: Scenario, design: Design
) -> list[Path]:
    """Write the figures that apply to `OUT/figures/` (PNG); return their paths."""
    folder = OutputFolder.create(out_dir).sub("figures")
    written: list[Path] = []

    def save(fig: Figure, stem: str) -> None:
        written.extend(save_figure(fig, folder, stem, formats=("png",), dpi=120))

    runs = band_runs(out_dir, scenario, design)
    kinds = _joint_kinds(scenario, design)
    if runs:
        save(
            error_bands(runs, f"{scenario.name}: tracking error across samples"),
            "error_bands",
        )
    for metric in ("steady_state_error", "rms_error", "max_error", "control_effort"):
        save(metric_histograms(table, metric, design.cases, kinds), f"hist_{metric}")
    if len(design.grid) == 2 and all(len(a.columns()) == 1 for a in design.grid):
        save(grid_heatmap(table, design), "heatmap_steady_state_error")
    return written
