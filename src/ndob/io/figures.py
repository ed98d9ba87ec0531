"""Writing figures: `save_figure` (PNG and SVG, atomically) and the study's two figures.

- `joint_positions_figure`: one panel per joint with the reference and each case's q(t)
  (the paper's Fig. 2: reference, without the observer, with it);
- `disturbance_figure`: one panel per joint with the true τ_d(t) and the estimate τ̂_d(t)
  (the paper's Fig. 3).

Both are drawn by `ndob.plots.timeseries`, as `SimulationResult.plot` is; the Agg backend
is selected here (no display needed to write files).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from ndob.io.files import OutputFolder
from ndob.plots.common import decimated
from ndob.plots.timeseries import disturbance_figure, joint_positions_figure

__all__ = ["decimated", "disturbance_figure", "joint_positions_figure", "save_figure"]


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
