"""`ComparisonResult`: a comparison's runs and their statistics, labelled, with `plot()`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ndob.compare.design import CompareDesign
from ndob.scenario.spec import Scenario


@dataclass(frozen=True, eq=False)
class ComparisonResult:
    """What `ndob compare` measured.

    Attributes:
        table: one row per run (`ndob.compare.run`: the sample's columns, every metric of
            `ndob.compare.metrics`, `diverged`, `error`, `path`).
        summary: per (disturbance case, noise level, method), each metric's mean over seeds,
            standard deviation and 95 % confidence half-width (`ndob.compare.report.summarize`).
        tradeoff: per (observer, bandwidth), estimation delay and noise amplification.
        design: the `[compare]` design that was run.
    """

    table: pd.DataFrame
    summary: pd.DataFrame
    tradeoff: pd.DataFrame
    design: CompareDesign

    @classmethod
    def from_table(
        cls, table: pd.DataFrame, design: CompareDesign | Scenario | str | Path
    ) -> ComparisonResult:
        """The statistics of `table` (what `run_compare` returns) under its design, given as
        the design, its scenario or the scenario's path."""
        from ndob.compare.design import parse_design
        from ndob.compare.report import summarize, tradeoff
        from ndob.sweep.samples import as_scenario

        if not isinstance(design, CompareDesign):
            design = parse_design(as_scenario(design))
        return cls(table, summarize(table, design), tradeoff(table, design), design)

    def plot(
        self, metric: str = "tracking_rms", noise: float | None = None, fig: Any = None
    ) -> tuple[Any, np.ndarray]:
        """Bars of one metric per disturbance case and observer, error bars the 95 %
        confidence interval over seeds, one panel per law; `noise`: the noise level (default
        the largest, as in the report); `fig`: an empty figure to draw into. Returns
        (figure, the panels as a 1-D array) for further styling."""
        from ndob.compare.figures import metric_figure

        level = max(self.design.noise_levels) if noise is None else float(noise)
        cases = [c.name for c in self.design.cases]
        return metric_figure(self.summary, metric, level, cases, fig)
