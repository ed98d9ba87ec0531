"""Write a `ReplayResult` to a folder: τ̂ tables, `report.md`, figures.

- `tau_hat.parquet`, `tau_hat.csv`: `ReplayResult.columns()` (t, measured τ, each τ̂);
- `report.md` and the same as a self-contained `report.html` (`ndob.io.html`): per
  observer and joint, the RMS, maximum and 99.9th percentile of |τ̂|
  (on a contact-free log: the false-alarm baselines of a threshold), with the log's source,
  time base and each observer's path;
- `figures/torques.png`: measured τ and every τ̂ per joint over time;
  `figures/histograms.png`: the distribution of τ̂ per joint and observer;
- with detection reports (`ndob.logs.replay_detect`): a "Detection" section in `report.md`
  (thresholds, false alarms on the calibration logs, the contacts table) and
  `figures/contacts.png` (τ̂ of the watched joints, ±θ, the contacts shaded);
- the figures are drawn by `ndob.plots.replay` (as `ReplayResult.plot` is) and shown at the
  end of the report.

Every file is written atomically below the output folder (`ndob.io.files.OutputFolder`),
under the folder's lock.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ndob.io.files import OutputFolder
from ndob.io.html import write_html
from ndob.logs.replay_result import ReplayResult


def report_text(result: ReplayResult) -> str:
    """`report.md` (module docs)."""
    meta = result.metadata
    lines = [
        "# Replay",
        "",
        f"- log: `{meta.get('source')}`, {result.t.size} samples over "
        f"{float(result.t[-1] - result.t[0]):.6g} s (time base: {meta.get('time_base')})",
        f"- Δt: min {float(np.min(np.diff(result.t))):.6g} s, max "
        f"{float(np.max(np.diff(result.t))):.6g} s; observers tuned with the period "
        f"{meta.get('tuning_period'):.6g} s ({meta.get('tuning_period_source')})",
        f"- reference rows: {meta.get('reference')}",
        f"- q̇: {'estimated by ' + str(meta['velocity']) if meta.get('velocity') else 'the log'}",
        "",
        "|τ̂| per joint (N·m or N). On a log without contacts these are what the model's errors "
        "and the sensors' noise make each observer show: a detection threshold must sit above "
        "the 99.9th percentile.",
        "",
    ]
    for name in result.observers:
        cls = meta.get("observers", {}).get(name, "")
        path = meta.get("paths", {}).get(name, "")
        lines += [f"## {name} ({cls}, {path})", "", "| joint | RMS | max | 99.9th percentile |"]
        lines.append("|---|---|---|---|")
        stats = result.summary(name)
        for j, joint in enumerate(result.joint_names):
            lines.append(
                f"| {joint} | {stats['rms'][j]:.4g} | {stats['max'][j]:.4g} | "
                f"{stats['p99.9'][j]:.4g} |"
            )
        lines.append("")
    return "\n".join(lines)


def _figures(
    result: ReplayResult, folder: OutputFolder, detection: Mapping[str, Any] | None
) -> list[Path]:
    """`torques.png`, `histograms.png` and, with detection reports, `contacts.png`
    (drawn by `ndob.plots.replay`, as `ReplayResult.plot` is)."""
    from ndob.io.figures import save_figure
    from ndob.plots.replay import contacts_figure, histogram_figure, replay_figure

    paths = save_figure(replay_figure(result)[0], folder, "torques", ("png",))
    paths += save_figure(histogram_figure(result), folder, "histograms", ("png",))
    if detection:
        paths += save_figure(contacts_figure(result, detection), folder, "contacts", ("png",))
    return paths


def write_replay(
    result: ReplayResult,
    out: str | Path,
    figures: bool = True,
    detection: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Write the files of the module docs into `out` (`detection`: observer → its
    `ndob.logs.replay_detect.ContactReport`); returns their paths."""
    from ndob.logs.replay_detect import report_lines

    folder = OutputFolder.create(out)
    written: list[Path] = []
    with folder.lock("replay"):
        frame = result.to_dataframe()
        with folder.atomic("tau_hat.parquet") as handle:
            frame.to_parquet(handle, index=False)
        with folder.atomic("tau_hat.csv") as handle:
            handle.write(frame.to_csv(index=False).encode("utf-8"))
        if figures:
            drawn = _figures(result, folder.sub("figures"), detection)
        else:
            drawn = []
        text = report_text(result)
        if detection:
            text += "\n".join(["", *report_lines(detection, result.joint_names, result.t[0])])
        if drawn:
            text += "\n".join(
                ["", "## Figures", "", *(f"![{p.stem}](figures/{p.name})\n" for p in drawn)]
            )
        report = folder.write_text("report.md", text)
        page = write_html(report)
        written += [folder.file("tau_hat.parquet"), folder.file("tau_hat.csv"), report, page]
        written += drawn
    return written
