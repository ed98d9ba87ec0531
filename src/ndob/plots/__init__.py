"""Figures drawn from ndob's results, one drawing function per kind of panel.

Every result's `.plot()` and every report writer draw through these modules, so a figure
has one style wherever it appears:

- `ndob.plots.timeseries`: q and q_d, τ_d and τ̂_d per joint (`SimulationResult.plot`, the
  study's Fig. 2 and Fig. 3);
- `ndob.plots.histograms`: per-sample metrics per joint (`BatchResult.plot`, the sweep's
  histograms);
- `ndob.plots.replay`: measured τ and each observer's τ̂_d over a log, thresholds and
  detected contacts (`ReplayResult.plot`, the replay report's figures).

The comparison's bars are in `ndob.compare.figures` (they read its summary table).
This package sits low in the import graph (it knows the results by their attributes only),
and matplotlib is imported here, never by `import ndob`.
"""
