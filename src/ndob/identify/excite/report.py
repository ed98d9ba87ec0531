"""What `ndob excite` writes: `excitation.toml`, `report.md`, `excitation.png` / `.svg`.

- `excitation.toml`: a `[reference]` table of kind `fourier` that a scenario file takes as
  it is (`ndob run`), every number written with Python's `repr` (it reads back to the same
  double), the start posture and the condition number in comments;
- `report.md`: the condition number of a random feasible start and of the design, every
  setting (defaults included), and per joint the limits, the margin and the peaks;
- `excitation.{png,svg}`: q, q̇ and q̈ of every joint over one period, limits dashed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ndob.identify.excite.search import ExcitationResult
from ndob.io.files import OutputFolder
from ndob.io.report import md


def _numbers(values: Any) -> str:
    return "[" + ", ".join(repr(float(v)) for v in np.ravel(values)) + "]"


def reference_toml(result: ExcitationResult, model_name: str) -> str:
    """The `[reference]` snippet (module docs)."""
    ref = result.reference
    lines = [
        f"# ndob excite: a Fourier excitation for {model_name!r}: {ref.harmonics} harmonics of "
        f"{ref.base_frequency!r} Hz, one period = {ref.period!r} s",
        f"# cond of the base regressor over one period: {result.condition_number:.6g} "
        f"(a random feasible start: {result.initial_condition_number:.6g})",
        "# start posture q(0), where the robot must stand at rest when the reference starts:",
        f"#   {_numbers(result.start_posture)}",
        "# paste the table below into a scenario file in place of its [reference]",
        "[reference]",
        'kind = "fourier"',
        f"base_frequency = {ref.base_frequency!r}",
        f"offset = {_numbers(ref.offset)}",
        "a = [",
        *(f"    {_numbers(row)}," for row in ref.a),
        "]",
        "b = [",
        *(f"    {_numbers(row)}," for row in ref.b),
        "]",
        "",
    ]
    return "\n".join(lines)


def _g(x: float) -> str:
    return f"{x:.4g}"


def report_text(result: ExcitationResult, model_name: str, names: tuple[str, ...]) -> str:
    """`report.md` (module docs)."""
    lim, pk, st = result.limits, result.peaks, result.settings
    lines = [
        f"# Excitation for {md(model_name)}",
        "",
        f"- **Condition number** of the base regressor over one period: "
        f"**{result.condition_number:.4g}**, against {result.initial_condition_number:.4g} "
        "for a random feasible start (the first restart's, scaled onto the limits the same way).",
        f"- {len(result.base_columns)} base columns (QR with pivoting, tolerance "
        f"{st['base_tolerance']:g} relative to the largest pivot).",
        f"- One period: {result.period:.6g} s; it starts and ends at rest (q̇ = q̈ = 0).",
        f"- Start posture q(0) (rad): {_numbers(result.start_posture)}",
        f"- Offset q₀ (centre of the motion): {md(st['offset'])}.",
        f"- Method: {md(st['method'])}.",
        f"- Designed in {result.seconds:.1f} s.",
        "",
        "## Settings (every value the design used, defaults included)",
        "",
        "| setting | value |",
        "|---|---|",
    ]
    for key in ("harmonics", "base_frequency", "samples_per_period", "seed", "restarts"):
        lines.append(f"| {key} | {st[key]} |")
    lines += [
        f"| max_iterations (per stage) | {st['max_iterations']} |",
        f"| joint_terms | {md(', '.join(st['joint_terms']) or 'none')} |",
        f"| margin | {lim.margin:g} |",
        f"| position limits | from {md(lim.sources['position'])} |",
        f"| velocity limits | from {md(lim.sources['velocity'])} |",
        f"| acceleration limits | {md(lim.sources['acceleration'])} |",
        "",
        "## Restarts",
        "",
        "| restart | cond at the random start | cond at the end | iterations |",
        "|---|---|---|---|",
    ]
    for k, (start, end, its) in enumerate(result.restart_conditions):
        lines.append(f"| {k + 1} | {start:.4g} | {end:.4g} | {its} |")
    lines += [
        "",
        "## Limits and peaks per joint",
        "",
        "Peaks on a grid of 64 N points per period; the design keeps the continuous "
        "trajectory within the limits less the margin (the usable range).",
        "",
        "| joint | q min | q max | usable range | limits | max abs q̇ | limit | max abs q̈ | limit |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for j, name in enumerate(names):
        lines.append(
            f"| {md(name)} | {_g(pk['position_min'][j])} | {_g(pk['position_max'][j])} | "
            f"[{_g(lim.usable_lower[j])}, {_g(lim.usable_upper[j])}] | "
            f"[{_g(lim.lower[j])}, {_g(lim.upper[j])}] | {_g(pk['velocity'][j])} | "
            f"{_g(lim.velocity[j])} | {_g(pk['acceleration'][j])} | {_g(lim.acceleration[j])} |"
        )
    lines += [
        "",
        "Units: rad, rad/s, rad/s² (m, m/s, m/s² for a prismatic joint).",
        "",
        "![q, q̇ and q̈ over one period](excitation.png)",
        "",
        "## Using it",
        "",
        "`excitation.toml` holds a `[reference]` table for a scenario file. Bring the robot "
        "to q(0) at rest, run whole periods, and log q, q̇ and the joint torque; the "
        "positions are not checked for collisions with the robot itself or its "
        "surroundings, so keep the limits to the free workspace.",
        "",
    ]
    return "\n".join(lines)


def _figure(result: ExcitationResult, names: tuple[str, ...]) -> object:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref, lim = result.reference, result.limits
    t = np.linspace(0.0, ref.period, 64 * ref.harmonics + 1)
    rows = [ref.evaluate(float(s)) for s in t]
    signals = [
        np.array([r.position for r in rows]),
        np.array([r.velocity for r in rows]),
        np.array([r.acceleration for r in rows]),
    ]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    labels = ("q (rad)", "q̇ (rad/s)", "q̈ (rad/s²)")
    for k, (ax, sig, label) in enumerate(zip(axes, signals, labels, strict=True)):
        for j, name in enumerate(names):
            (line,) = ax.plot(t, sig[:, j], lw=1.0, label=name)
            bounds = (
                (lim.usable_lower[j], lim.usable_upper[j])
                if k == 0
                else (
                    (-lim.usable_velocity[j], lim.usable_velocity[j])
                    if k == 1
                    else (-lim.usable_acceleration[j], lim.usable_acceleration[j])
                )
            )
            for b in bounds:
                ax.axhline(b, color=line.get_color(), ls=":", lw=0.6)
        ax.set_ylabel(label)
    handles, labels_ = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels_, fontsize=7, ncol=min(len(names), 7), loc="lower center")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(
        f"One period of the excitation (cond = {result.condition_number:.3g}); usable limits dotted"
    )
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 1.0))  # room for the legend below
    return fig


def write_excitation(
    result: ExcitationResult, out: str | Path, model_name: str, figures: bool = True
) -> list[Path]:
    """Write the files of the module docs into `out`; returns their paths."""
    from ndob.io.figures import save_figure

    folder = OutputFolder.create(out)
    names = result.joint_names
    with folder.lock("excite"):
        written = [
            folder.write_text("excitation.toml", reference_toml(result, model_name)),
            folder.write_text("report.md", report_text(result, model_name, names)),
        ]
        if figures:
            written += save_figure(_figure(result, names), folder, "excitation")  # type: ignore[arg-type]
    return written
