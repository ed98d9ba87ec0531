"""`report.md`: what a reader needs to cite the run — figures, numbers, Theorem 1, erratum."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ndob.io.files import atomic_write_text
from ndob.results import SimulationResult
from ndob.units import joint_units

if TYPE_CHECKING:
    from ndob.scenario.spec import Scenario

_MARKDOWN = str.maketrans({c: "\\" + c for c in "\\`*_[]<>|~#"})


def md(text: object) -> str:
    """`text` safe inside a Markdown table cell or sentence: specials escaped, one line."""
    return " ".join(str(text).split()).translate(_MARKDOWN)


def _fmt(x: float | None) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.3g}"


def _table(
    metrics: dict[str, Any], joints: tuple[str, ...], key: str, labels: dict[str, str]
) -> list[str]:
    lines = ["| case | " + " | ".join(joints) + " |", "|---|" + "---|" * len(joints)]
    for name, m in metrics["cases"].items():
        if key not in m:
            continue
        flag = " (diverged)" if m["diverged"] else ""
        lines.append(
            f"| {md(labels.get(name, name))}{flag} | " + " | ".join(_fmt(v) for v in m[key]) + " |"
        )
    return lines


def headline_metric(metrics: dict[str, Any]) -> str:
    """`steady_state_error` when the reference holds still somewhere, else `rms_error`."""
    first = next(iter(metrics["cases"].values()))
    finite = [v for v in first["steady_state_error"] if v is not None and math.isfinite(v)]
    return "steady_state_error" if finite else "rms_error"


def _ratio_lines(metrics: dict[str, Any], joints: tuple[str, ...]) -> list[str]:
    cases = metrics["cases"]
    if "ctc" not in cases or "dob" not in cases:
        return []
    key = headline_metric(metrics)
    a = np.asarray([np.nan if v is None else v for v in cases["ctc"][key]], float)
    b = np.asarray([np.nan if v is None else v for v in cases["dob"][key]], float)
    if not (np.isfinite(a).any() and np.isfinite(b).any()):
        return []
    with np.errstate(divide="ignore", invalid="ignore"):
        per = a / b
        sum_ratio = float(np.nansum(a) / np.nansum(b)) if np.nansum(b) > 0 else float("nan")
    label = key.replace("_", " ")
    return [
        "",
        f"{label.capitalize()} without / with the observer, per joint: "
        + ", ".join(f"{j} {_fmt(float(r))}×" for j, r in zip(joints, per, strict=True))
        + f"; summed over the joints: {_fmt(sum_ratio)}×.",
    ]


def _theorem1(metrics: dict[str, Any]) -> list[str]:
    lines = ["## Theorem 1 for the gains used", ""]
    if not metrics["theorem1"]:
        return [*lines, "No case uses the paper's observer.", ""]
    for name, rep in metrics["theorem1"].items():
        lines.append(
            f"- {md(name)}: K_p = {rep['kp']}, K_v = {rep['kv']}, α = {rep['alpha']}, γ = {rep['gamma']}."
        )
        lyap_ok = rep["lyapunov_positive_definite"]
        lam = _fmt(rep["min_eig_lyapunov_matrix"])
        checks = [
            ("K_p symmetric positive definite", rep["kp_spd"]),
            ("K_v symmetric positive definite", rep["kv_spd"]),
            (
                f"K_v > γI (λ_min(K_v − γI) = {_fmt(rep['min_eig_kv_minus_gamma'])})",
                rep["kv_greater_than_gamma"],
            ),
            ("α > 0", rep["alpha_positive"]),
            ("γ > 0", rep["gamma_positive"]),
            (
                f"K_p + γK_v − γ²I > 0 (λ_min = {lam}), so V is "
                + ("positive definite" if lyap_ok else "**not** positive definite"),
                lyap_ok,
            ),
        ]
        lines += [f"  - {'holds' if ok else '**fails**'}: {text}" for text, ok in checks]
    lines += [
        "",
        "The conditions are sufficient, not necessary: ndob warns but does not refuse gains "
        "that fail them (NOTES.md §2). The tracking results above show whether the loop "
        "converged anyway.",
        "",
    ]
    return lines


def _erratum(scenario: Scenario, metrics: dict[str, Any], joints: tuple[str, ...]) -> list[str]:
    paper = {k: c.observer.keys for k, c in scenario.cases.items() if c.observer.kind == "paper"}
    printed = [k for k, keys in paper.items() if keys["coupling_sign"] == "printed"]
    corrected = [k for k, keys in paper.items() if keys["coupling_sign"] == "corrected"]
    if not printed or not corrected:
        return []
    p, c = printed[0], corrected[0]
    mp, mc = metrics["cases"][p], metrics["cases"][c]
    lines = [
        "## The sign erratum of eqs. (10)–(11)",
        "",
        "From (1) and (9), with Δq = q_d − q and Δτ_d = τ_d − τ̂_d, the closed loop is "
        "Δq̈ + K_vΔq̇ + K_pΔq = −M⁻¹(q)Δτ_d; the paper prints +M⁻¹Δτ_d in (10). With the "
        "correct sign, the cross terms of V̇ in the proof of Theorem 1 cancel only if the "
        "coupling term enters the observer (11) with a minus sign, "
        "ż = −Lz + L(Cq̇ + G − τ − p) − M⁻¹(q)(Δq̇ + γΔq); then V̇ is exactly (15). With the "
        "sign as printed the cross terms add up instead (−2sᵀM⁻¹Δτ_d, s = Δq̇ + γΔq) and the "
        "loop can be unstable. ndob uses the corrected sign by default; "
        '`coupling_sign = "printed"` reproduces the paper\'s equation.',
        "",
        "Evidence from this run:",
        "",
    ]
    key = headline_metric(metrics)
    label = key.replace("_", " ")
    if mp["diverged"]:
        lines.append(f"- {md(p)} (printed sign) **diverged**: {md(mp['error'])}.")
    elif mc["diverged"]:
        lines.append(f"- {md(c)} (corrected sign) diverged: {md(mc['error'])}.")
    else:
        ratios = [
            (a / b if (a is not None and b) else float("nan"))
            for a, b in zip(mp[key], mc[key], strict=True)
        ]
        finite = [r for r in ratios if math.isfinite(r)]
        if finite:
            worst = max(
                range(len(ratios)), key=lambda k: ratios[k] if math.isfinite(ratios[k]) else -1
            )
            lines.append(
                f"- {md(p)} (printed sign) did not diverge within the run; its {label} relative "
                f"to {md(c)} (corrected) is "
                + ", ".join(f"{j} {_fmt(r)}×" for j, r in zip(joints, ratios, strict=True))
                + f"; worst on {joints[worst]} ({_fmt(ratios[worst])}×)."
            )
    spectral = metrics["theorem1"].get(p, {}).get("one_joint_spectral_abscissa")
    if spectral is not None:
        rep = metrics["theorem1"][p]
        lines.append(
            f"- One joint of inertia {spectral['inertia']:g} kg·m² (the size of p5) with the "
            f"gains of {md(p)} (K_p = {rep['kp']}, K_v = {rep['kv']}, α = {rep['alpha']}, "
            f"γ = {rep['gamma']}): the largest real part of the closed-loop eigenvalues is "
            f"{spectral['printed']:+.3f} s⁻¹ with the printed sign and "
            f"{spectral['corrected']:+.3f} s⁻¹ with the corrected one."
        )
    lines.append("")
    return lines


def _path_label(case: dict[str, Any]) -> str:
    """ "compiled", or "python (why)" when a case could not run compiled."""
    path, reason = str(case.get("path")), case.get("path_reason")
    return f"{path} ({reason})" if path != "compiled" and reason else path


def _stage_lines(result: SimulationResult) -> list[str]:
    """What the controller measured and what the plant received: the run's sensing and
    actuation stages (docs/sensing.md), from its metadata; nothing when there are none."""

    def shown(value: object) -> str:
        if isinstance(value, list):
            distinct = {f"{v:.4g}" if isinstance(v, float) else str(v) for v in value}
            return (
                next(iter(distinct))
                if len(distinct) == 1
                else "["
                + ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in value)
                + "]"
            )
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    lines = []
    for side in ("sensing", "actuation"):
        stages = result.metadata.get(side) or []
        if stages:
            text = "; ".join(
                f"{st['stage']} ("
                + ", ".join(f"{k} {shown(v)}" for k, v in st.items() if k != "stage")
                + ")"
                for st in stages
            )
            lines += [f"{side.capitalize()} stages, in order: {md(text)}.", ""]
    return lines


def write_report(
    path: Path,
    scenario: Scenario,
    metrics: dict[str, Any],
    results: dict[str, SimulationResult],
    labels: dict[str, str],
) -> None:
    """Write the Markdown report of a study."""
    first = next(iter(results.values()))
    joints = first.joint_names
    sim = scenario.simulation
    units = ", ".join(
        f"{j} [{joint_units(k)[0]}]" for j, k in zip(joints, first.joint_kinds, strict=True)
    )
    lines = [
        f"# {scenario.name}",
        "",
        scenario.description,
        "",
        f"Scenario file: `{Path(scenario.source).name}`. Simulated {sim.duration} s; control "
        f"period {sim.control_period} s with zero-order hold; plant integrated by "
        f"{sim.integrator} at {sim.plant_step} s (mode {sim.mode}); path(s): "
        + ", ".join(sorted({_path_label(m) for m in metrics["cases"].values()}))
        + ".",
        "",
        *_stage_lines(first),
        "Versions: " + ", ".join(f"{k} {v}" for k, v in metrics["versions"].items()) + ".",
        "",
        "## Figures",
        "",
        "![Joint positions](fig2_joint_positions.png)",
        "",
    ]
    if (path.parent / "fig3_disturbances.png").exists():
        lines += ["![Disturbance tracking](fig3_disturbances.png)", ""]
    diverged = [(k, m) for k, m in metrics["cases"].items() if m["diverged"]]
    if diverged:
        lines += ["## Diverged cases", ""]
        lines += [
            f"- {md(labels.get(k, k))} (`{k}`) **diverged**: {md(m['error'])}. Its metrics "
            "below cover the samples before the divergence."
            for k, m in diverged
        ]
        lines.append("")
    lines += [
        "## Metrics",
        "",
        f"Units: {units}. Steady-state error is the mean |Δq| over the last quarter of each "
        "constant stretch of the reference.",
        "",
        "### Steady-state error",
        "",
        *_table(metrics, joints, "steady_state_error", labels),
        *_ratio_lines(metrics, joints),
        "",
        "### RMS tracking error",
        "",
        *_table(metrics, joints, "rms_error", labels),
        "",
        "### Maximum tracking error",
        "",
        *_table(metrics, joints, "max_error", labels),
        "",
        "### RMS disturbance-estimation error (N·m or N)",
        "",
        *_table(metrics, joints, "disturbance_rms_error", labels),
        "",
        "### Control effort, RMS torque (N·m or N)",
        "",
        *_table(metrics, joints, "control_effort", labels),
        "",
        *_theorem1(metrics),
        *_erratum(scenario, metrics, joints),
        "## Files",
        "",
        "`metrics.json` (all numbers above), `timeseries/<case>.csv` with `.json` metadata, "
        "and the figures as PNG and SVG.",
        "",
    ]
    atomic_write_text(path, "\n".join(lines))
