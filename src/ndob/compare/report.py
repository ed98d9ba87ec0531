"""The comparison's outputs: summary tables (Parquet and Markdown), figures, `compare.md`.

- `summary.parquet`: per (case, noise level, method) on the main samples, each metric's
  mean over seeds, its sample standard deviation and the half-width of its 95 % confidence
  interval (Student t, n − 1 degrees of freedom; 0 for one seed), and the count of runs that
  diverged or failed.
- `tradeoff.parquet`: per (observer, bandwidth), the estimation delay on the delay case and
  the noise amplification (τ̂ spread) on the noise case, for the first law.
- `figures/metric_<name>.png`: bars of one metric per method and case, error bars the 95 % CI;
  `figures/tradeoff.png`: estimation delay against noise amplification as the bandwidth is
  swept, one curve per observer (both axes logarithmic).
- `compare.md`: the design, the headline table (the largest noise level on each case, mean
  ± CI), per metric which method wins it on each case, and the figures; `report.html`: the
  same page, self-contained, its tables sortable (`ndob.io.html`).
- with a collision detector (`[compare] detection_threshold`), a "Collision detection"
  section: per method, case and noise level, the case's collisions, the mean detection
  delay, false alarms per minute and missed detections per run (`collision_detection`).
- `timing.json` / the report's last table: loop time per control step with each observer
  (best of 5 runs of the noise case), and the difference to no observer: the observer's
  own cost (its estimate, update and the model evaluations only it needs).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ndob.compare.design import CompareDesign
from ndob.compare.metrics import METRICS, UNITS
from ndob.errors import NdobError
from ndob.io.files import OutputFolder
from ndob.io.html import write_html
from ndob.io.report import md
from ndob.scenario.spec import Scenario

#: Lower is better for every metric.
HEADLINE = ("tracking_rms", "estimation_rmse", "estimation_delay", "estimate_std", "control_effort")


def _t95(count: int) -> float:
    if count < 2:
        return 0.0
    from scipy.stats import t

    return float(t.ppf(0.975, count - 1))


def summarize(table: pd.DataFrame, design: CompareDesign) -> pd.DataFrame:
    """Mean, std and 95 % CI half-width of each metric per (case, noise, method)."""
    main = table[~table["tradeoff"]]
    rows = []
    for (case, noise, method), group in main.groupby(["disturbance", "noise", "case"], sort=False):
        ok = group[group["error"].isna() & ~group["diverged"]]
        row: dict[str, Any] = {
            "disturbance": case,
            "noise": noise,
            "method": method,
            "observer": group["observer"].iloc[0],
            "law": group["law"].iloc[0],
            "runs": len(group),
            "diverged": int(group["diverged"].sum()),
            "failed": int(group["error"].notna().sum() - group["diverged"].sum()),
        }
        for m in METRICS:
            values = ok[m].to_numpy(dtype=float)
            values = values[np.isfinite(values)]
            n = len(values)
            row[f"{m}_mean"] = float(values.mean()) if n else math.nan
            row[f"{m}_std"] = float(values.std(ddof=1)) if n > 1 else (0.0 if n else math.nan)
            row[f"{m}_ci95"] = _t95(n) * row[f"{m}_std"] / math.sqrt(n) if n > 1 else 0.0
        rows.append(row)
    return pd.DataFrame(rows)


def tradeoff(table: pd.DataFrame, design: CompareDesign) -> pd.DataFrame:
    """Delay and noise amplification per (observer, bandwidth), first law (module docs)."""
    law = design.methods[0].law
    part = table[table["tradeoff"] & (table["law"] == law)]
    rows = []
    for (observer, omega), group in part.groupby(["observer", "bandwidth"], sort=False):
        delay = group[group["disturbance"] == design.delay_case]["estimation_delay"]
        spread = group[group["disturbance"] == design.noise_case]["estimate_std"]
        rows.append(
            {
                "observer": observer,
                "bandwidth": float(omega),
                "estimation_delay": float(delay.mean()) if len(delay) else math.nan,
                "noise_amplification": float(spread.mean()) if len(spread) else math.nan,
            }
        )
    return pd.DataFrame(rows)


def _fmt(mean: float, ci: float) -> str:
    if not math.isfinite(mean):
        return "–"
    return f"{mean:.3g} ± {ci:.2g}" if ci > 0 else f"{mean:.3g}"


def headline(summary: pd.DataFrame, design: CompareDesign) -> str:
    """The Markdown headline table: each case at its largest noise level (module docs)."""
    lines = []
    loud = max(design.noise_levels)
    cols = " | ".join(f"{m} ({md(UNITS[m])})" for m in HEADLINE)  # md: "rad|m" splits no cell
    for case in design.cases:
        part = summary[(summary["disturbance"] == case.name) & (summary["noise"] == loud)]
        if part.empty:
            continue
        title = case.label or case.name
        lines += [f"**{title}** (noise × {loud:g})", "", f"| method | {cols} |"]
        lines.append("|" + "---|" * (len(HEADLINE) + 1))
        for _, row in part.iterrows():
            cells = " | ".join(_fmt(row[f"{m}_mean"], row[f"{m}_ci95"]) for m in HEADLINE)
            flag = f" ({row['diverged']} diverged)" if row["diverged"] else ""
            lines.append(f"| `{row['method']}`{flag} | {cells} |")
        lines.append("")
    return "\n".join(lines)


def overview(summary: pd.DataFrame, design: CompareDesign) -> str:
    """One row per observer with the first law: the delay to 90 % on the delay case without
    noise, the τ̂ spread on the noise case at the largest noise level, the estimation RMSE on
    every other case at that level, and the tracking RMS averaged over the cases there."""
    law = design.methods[0].law
    loud = max(design.noise_levels)
    others = [c.name for c in design.cases if c.name not in (design.delay_case, design.noise_case)]
    head = ["observer"]
    if design.delay_case:
        head.append(f"delay, {design.delay_case} (s)")
    if design.noise_case and loud > 0:
        head.append(f"τ̂ spread, {design.noise_case}")
    head += [f"τ̂ RMSE, {c}" for c in others] + ["tracking RMS, mean"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    part = summary[summary["law"] == law]

    def value(case: str | None, noise: float, metric: str, observer: str) -> float:
        rows = part[
            (part["disturbance"] == case)
            & (part["noise"] == noise)
            & (part["observer"] == observer)
        ]
        return float(rows[f"{metric}_mean"].iloc[0]) if len(rows) else math.nan

    for observer in dict.fromkeys(part["observer"]):
        cells = [f"`{observer}`"]
        if design.delay_case:
            cells.append(_fmt(value(design.delay_case, 0.0, "estimation_delay", observer), 0))
        if design.noise_case and loud > 0:
            cells.append(_fmt(value(design.noise_case, loud, "estimate_std", observer), 0))
        cells += [_fmt(value(c, loud, "estimation_rmse", observer), 0) for c in others]
        track = part[(part["noise"] == loud) & (part["observer"] == observer)]["tracking_rms_mean"]
        cells.append(_fmt(float(track.mean()), 0))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def collision_detection(summary: pd.DataFrame, design: CompareDesign, duration: float) -> str:
    """The Markdown section of the detection metrics (empty without a detector): the rule,
    then per method, case and noise level the case's collisions (onsets in [settle,
    duration]), the mean detection delay (ms, ± 95 % CI over seeds), false alarms per
    minute and missed detections per run."""
    d = design.detector
    if d is None:
        return ""
    if d.statistic == "norm":
        weights = "" if d.weights is None else f", weights w = {d.weights}"
        rule = f"‖τ̂_d‖_W > θ = {d.threshold}{weights}"
    else:
        rule = f"|τ̂_d,j| > θ_j = {d.threshold} on some joint j"
    lines = [
        "## Collision detection",
        "",
        f"Detection: {rule}; hold-off {d.hold_off:g} s; a detection counts for a collision "
        f"within {design.detection_window:g} s of its onset (`ndob.analysis.collision`; "
        "Haddadin, De Luca and Albu-Schäffer, IEEE T-RO 2017). Delay: mean over the detected "
        "collisions (– if none was); false alarms: detections outside every collision's "
        f"window, per minute of the time outside them; all after t = {design.settle:g} s.",
        "",
        "| method | case | noise | collisions | delay (ms) | false alarms / min | missed / run |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, row in summary.iterrows():
        case = design.case(row["disturbance"])
        count = sum(1 for c in case.collisions if design.settle <= c <= duration)
        delay = row["detection_delay_mean"] * 1e3, row["detection_delay_ci95"] * 1e3
        lines.append(
            f"| `{row['method']}` | {case.name} | {row['noise']:g} | {count} | {_fmt(*delay)} "
            f"| {_fmt(row['false_alarms_per_minute_mean'], row['false_alarms_per_minute_ci95'])}"
            f" | {_fmt(row['missed_detections_mean'], row['missed_detections_ci95'])} |"
        )
    lines.append("")
    return "\n".join(lines)


def winners(summary: pd.DataFrame, design: CompareDesign) -> list[str]:
    """Per headline metric and case, the method with the lowest mean (observers only, but
    for tracking); the τ̂ spread on the noise case only, the delay on the delay case only."""
    out = []
    loud = max(design.noise_levels)
    only = {"estimate_std": design.noise_case, "estimation_delay": design.delay_case}
    for m in HEADLINE:
        parts = []
        for case in design.cases:
            if m in only and case.name != only[m]:
                continue  # the τ̂ spread is noise amplification only with no disturbance
            part = summary[(summary["disturbance"] == case.name) & (summary["noise"] == loud)]
            part = part[part["observer"] != "none"] if m != "tracking_rms" else part
            part = part[np.isfinite(part[f"{m}_mean"].to_numpy(dtype=float))]
            if part.empty:
                continue
            best = part.loc[part[f"{m}_mean"].idxmin()]
            parts.append(f"{case.name}: `{best['method']}` ({best[f'{m}_mean']:.3g})")
        if parts:
            out.append(f"- lowest {m}: " + "; ".join(parts))
    return out


def observer_timing(scenario: Scenario, design: CompareDesign, repeat: int = 5) -> dict[str, Any]:
    """Loop time per control step per observer (first law, noise case or first case)."""
    from ndob.compare.runs import build_run
    from ndob.simulation.run import simulate

    samples = design.samples()
    case = design.noise_case or design.cases[0].name
    sample = next((s for s in samples if s.case == case), samples[0])
    law = design.methods[0].law
    times: dict[str, float] = {}
    steps = 0
    for method in design.methods:
        if method.law != law:
            continue
        try:
            _, built = build_run(scenario, design, sample, method)
            parts = (built.plant, built.controller, built.reference, built.settings)
            simulate(*parts, unstable="run")
        except NdobError:  # a method that cannot run, or diverges, has no timing
            times[method.observer] = math.nan
            continue
        best = math.inf
        for _ in range(repeat):
            start = time.perf_counter()
            simulate(*parts, unstable="run")
            best = min(best, time.perf_counter() - start)
        steps = int(round(built.settings.duration / built.settings.control_period))
        times[method.observer] = best / max(steps, 1)
    base = times.get("none")
    return {
        "law": law,
        "case": case,
        "steps": steps,
        "seconds_per_step": times,
        "observer_seconds_per_step": {
            k: (v - base if base is not None and math.isfinite(v) else math.nan)
            for k, v in times.items()
            if k != "none"
        },
    }


def write_figures(
    out: Path, summary: pd.DataFrame, trade: pd.DataFrame, design: CompareDesign
) -> list[Path]:
    """The comparison's figures under `out/figures`: `metric_<name>.png` per headline metric
    (mean and 95 % confidence interval over seeds, at the loudest noise level) and, when the
    design traces bandwidths, `tradeoff.png`, the delay-against-noise curve (drawn by
    `ndob.compare.figures`, as `ComparisonResult.plot` is); returns the paths written."""
    from ndob.compare.figures import metric_figure, tradeoff_figure
    from ndob.io.figures import save_figure

    folder = OutputFolder.create(out).sub("figures")
    written = []
    cases = [c.name for c in design.cases]
    for m in HEADLINE:
        fig, _ = metric_figure(summary, m, max(design.noise_levels), cases)
        written += save_figure(fig, folder, f"metric_{m}", ("png",))
    if not trade.empty:
        fig = tradeoff_figure(trade, design.delay_case, design.noise_case)
        written += save_figure(fig, folder, "tradeoff", ("png",))
    return written


def _stages(section: dict[str, Any]) -> str:
    """The enabled stages of a complete [sensing] or [actuation] section, as text."""
    from ndob.sensing.sensors import METHOD_KEYS

    parts = []
    for kind, keys in section.items():
        if kind == "preset" or not keys.get("enabled", True):
            continue
        shown = {k: v for k, v in keys.items() if k != "enabled"}
        if kind == "velocity":
            shown = {k: shown[k] for k in ("method", *METHOD_KEYS[shown["method"]])}
        text = ", ".join(
            f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in shown.items()
        )
        parts.append(f"{kind} ({text})" if text else kind)
    preset = f"preset {section['preset']}: " if section.get("preset") else ""
    return preset + ("; ".join(parts) if parts else "none")


def stage_lines(scenario: Scenario, design: CompareDesign) -> list[str]:
    """What the controller measured and what the plant received (docs/sensing.md): the
    scenario's stages, which torque the observer reads, and every case's own stages."""
    sim = scenario.simulation
    lines = [
        f"Sensing: {md(_stages(scenario.sensing.to_dict()))}. Actuation: "
        f"{md(_stages(scenario.actuation.to_dict()))}; torque limit "
        f"{sim.torque_limit or 'none'}. The observer reads the "
        f"{sim.observer_torque} torque.",
    ]
    for case in design.cases:
        for side in ("sensing", "actuation"):
            own = getattr(case, side)
            if own is not None:
                lines.append(f"- case `{case.name}`, {side}: {md(_stages(own))}")
    return [*lines, ""]


#: The names `write_report` writes in the output folder, refused up front if one is a link
#: (`ndob compare` checks them before it compiles and runs anything).
WRITES = ("compare.md", "report.html", "timing.json", "figures")


def write_report(
    out: Path,
    scenario: Scenario,
    design: CompareDesign,
    table: pd.DataFrame,
    timing: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Every output of the module docs; returns the summary frames and the headline text."""
    import pyarrow as pa

    from ndob.sweep.store import write_table

    folder = OutputFolder.create(out)
    summary = summarize(table, design)
    trade = tradeoff(table, design)
    write_table(folder, "summary.parquet", pa.Table.from_pandas(summary, preserve_index=False))
    write_table(folder, "tradeoff.parquet", pa.Table.from_pandas(trade, preserve_index=False))
    figures = write_figures(out, summary, trade, design)
    head = headline(summary, design)
    lines = [
        f"# Observer comparison: {scenario.name}",
        "",
        scenario.description,
        "",
        f"Methods: {', '.join(f'`{m}`' for m in design.method_names)}. Matched bandwidth "
        f"ω = {design.bandwidth:g} rad/s (every observer built by `from_bandwidth`); noise levels "
        f"{list(design.noise_levels)} × the scenario's [noise]; {design.seeds} paired seeds "
        f"(every method sees the same noise); statistics after t = {design.settle:g} s. "
        f"{len(table)} runs; mean ± 95 % CI half-width over seeds. Metrics: "
        "`ndob.compare.metrics`.",
        "",
        *stage_lines(scenario, design),
        f"## Overview (law `{design.methods[0].law}`, noise × {max(design.noise_levels):g})",
        "",
        overview(summary, design),
        "",
        "## Every case",
        "",
        head,
        "## Which method wins",
        "",
        *winners(summary, design),
        "",
    ]
    detection = collision_detection(summary, design, float(scenario.simulation.duration))
    if detection:
        lines += [detection]
    if not trade.empty:
        lines += [
            "## Bandwidth–noise trade-off",
            "",
            "| observer | ω (rad/s) | delay to 90 % (s) | τ̂ spread |",
            "|---|---|---|---|",
        ]
        for _, row in trade.iterrows():
            lines.append(
                f"| `{row['observer']}` | {row['bandwidth']:g} | {row['estimation_delay']:.3g} "
                f"| {row['noise_amplification']:.3g} |"
            )
        lines.append("")
    if timing:
        lines += [
            "## Compute time per control step",
            "",
            f"Law `{timing['law']}`, case `{timing['case']}`, {timing['steps']} steps, best of 5. "
            "The observer's cost is the loop's time with it minus the loop's time without "
            "one; differences of a few tenths of a microsecond are within timing noise.",
            "",
            "| observer | loop µs/step | observer µs/step |",
            "|---|---|---|",
        ]
        for name, value in timing["seconds_per_step"].items():
            own = timing["observer_seconds_per_step"].get(name, math.nan)
            own_text = "–" if name == "none" or not math.isfinite(own) else f"{1e6 * own:.2f}"
            lines.append(f"| `{name}` | {1e6 * value:.2f} | {own_text} |")
        lines.append("")
        folder.write_text("timing.json", json.dumps(timing, indent=2) + "\n")
    lines += ["## Figures", ""]
    lines += [f"![{p.stem}](figures/{p.name})\n" for p in figures]
    write_html(folder.write_text("compare.md", "\n".join(lines)), "report.html")
    return {
        "summary": summary,
        "tradeoff": trade,
        "headline": head,
        "overview": overview(summary, design),
        "detection": detection,
        "figures": figures,
    }
