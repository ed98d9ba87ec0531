"""The tuning's outputs as text: the Markdown table and the scenario TOML that runs every
family's recommendation (one `[cases.<kind>]` each; it loads with `ndob.scenario`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ndob.errors import ConfigError


def _ms(x: float) -> str:
    return f"{x * 1e3:.4g} ms" if math.isfinite(x) else "—"


def table(result: Any) -> str:
    """One row per family: bandwidth and gains, predicted delay, τ̂ noise (largest joint),
    detection delay, the whole loop's stability margin 1 − ρ and the observer's own 1 − ρ_obs."""
    setup = result.setup
    lines = [
        f"Requirement: {result.requirement.describe()}; T = {setup.control_period:g} s, "
        f"q₀ = {_vector(setup.q0)}, "
        f"σ_q = {_vector(setup.position_std)}, σ_q̇ = {_vector(setup.velocity_std)}.",
        "",
        "| family | bandwidth (rad/s) | gains | delay (63 %) | τ̂ noise σ (largest joint) | "
        "detection delay | margin 1 − ρ | observer's margin 1 − ρ_obs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for rec in result.recommendations:
        if not rec.found:
            lines.append(f"| {rec.family.kind} | — | {rec.reason} | | | | | |")
            continue
        p = rec.prediction
        lines.append(
            f"| {rec.family.kind} | {rec.bandwidth:.4g} | {rec.family.gains(setup, rec.bandwidth)} "
            f"| {_ms(p.delay)} | {p.worst_noise:.3g} (joint {int(np.argmax(p.noise)) + 1}) "
            f"| {_ms(p.detection_delay)} | {p.margin:.3g} | {p.observer_margin:.3g} |"
        )
    if result.theorem1 is not None:
        lines += [
            "",
            f"K_p = {result.kp}, K_v = {result.kv} with the paper observer's α and "
            f"γ = {setup.gamma:g}: {result.theorem1.summary()}",
        ]
    return "\n".join(lines)


def _vector(values: Any) -> str:
    arr = np.asarray(values, dtype=float)
    return f"{arr[0]:g}" if np.all(arr == arr[0]) else "[" + ", ".join(f"{v:g}" for v in arr) + "]"


def toml_value(value: Any) -> str:
    """A TOML value for a number, string, bool or list of them."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if not math.isfinite(float(value)):
            raise ConfigError(f"{value!r} has no TOML form for a scenario")
        return repr(float(value))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(toml_value(v) for v in list(value)) + "]"
    raise ConfigError(f"{value!r} has no TOML form for a scenario")


def _section(name: str, keys: dict[str, Any]) -> list[str]:
    return [f"[{name}]", *(f"{k} = {toml_value(v)}" for k, v in keys.items()), ""]


def scenario_toml(result: Any, duration: float) -> str:
    """A scenario holding the robot at q₀ under the sensor noise, one case per family with
    its recommended observer (families without a recommendation are left out, said in a
    comment)."""
    setup = result.setup
    n = setup.n_joints
    q0 = [float(v) for v in setup.q0]
    lines = [
        f"# ndob tune: {result.requirement.describe()}",
        "# One case per observer family at its recommended bandwidth (docs/tuning.md).",
    ]
    missing = [r.family.kind for r in result.recommendations if not r.found]
    if missing:
        lines.append(f"# No recommendation for: {', '.join(missing)}.")
    lines.append("")
    lines += _section(
        "scenario",
        {"name": "tuned", "description": f"ndob tune: {result.requirement.describe()}"},
    )
    lines += _section(
        "simulation",
        {
            "duration": float(duration),
            "control_period": setup.control_period,
            "plant_step": setup.control_period / 4.0,
        },
    )
    lines += _section(
        "noise",
        {
            "position_std": [float(v) for v in setup.position_std],
            "velocity_std": [float(v) for v in setup.velocity_std],
            "seed": 0,
        },
    )
    lines += _section("plant", dict(result.robot))
    lines += _section(
        "controller",
        {**result.robot, "law": "computed_torque", "kp": result.kp, "kv": result.kv},
    )
    lines += _section(
        "reference", {"kind": "step", "initial": q0, "final": q0, "time": [duration] * n}
    )
    for rec in result.recommendations:
        if not rec.found:
            continue
        keys = {"observer": rec.family.kind, **rec.family.keys(setup, rec.bandwidth)}
        keys["label"] = f"{rec.family.label} at {rec.bandwidth:.4g} rad/s"
        lines += _section(f"cases.{rec.family.kind}", keys)
    return "\n".join(lines)
