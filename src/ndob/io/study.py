"""Run every case of a scenario and write its outputs, one case at a time.

Each case's time series is written as soon as it finishes, so an interruption loses only
the case that was running. Outputs in the directory:

- `metrics.json`: `{"cases": {name: {...per-joint lists..., "diverged": bool}}, ...}`;
- `fig2_joint_positions.{png,svg}` and `fig3_disturbances.{png,svg}`;
- `timeseries/<case>.csv` and `.json` (each case's `SimulationResult`);
- `report.md`: figures, metrics table, Theorem 1 check and, when the scenario has a
  printed-sign case, the erratum with the evidence of the run.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

from ndob.analysis.metrics import compute_metrics
from ndob.controllers.theorem1 import check_theorem1
from ndob.io.figures import disturbance_figure, joint_positions_figure, save_figure
from ndob.io.report import write_report
from ndob.results import SimulationResult
from ndob.scenario.build import run_case


def versions() -> dict[str, str]:
    """Versions of ndob and of the libraries that shape its numbers."""
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("ndob", "numpy", "scipy", "pin", "mujoco", "numba"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _clean(value: Any) -> Any:
    """JSON-safe: NaN and inf become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    return value


def case_metrics(result: SimulationResult, with_observer: bool) -> dict[str, Any]:
    m = compute_metrics(result).to_dict(with_observer=with_observer)
    out: dict[str, Any] = dict(m)
    out["diverged"] = bool(result.diverged)
    out["error"] = result.error
    out["path"] = result.metadata.get("path")
    out["kernel"] = result.metadata.get("kernel")
    out["observer"] = result.metadata.get("observer")
    return out


def theorem1_for(scenario: dict[str, Any]) -> dict[str, Any]:
    """Theorem 1's report for every case with the paper's observer."""
    out = {}
    ctrl = scenario["controller"]
    for name, case in scenario["cases"].items():
        if case["observer"] != "paper":
            continue
        kp = case["kp"] if case["kp"] != [] else ctrl["kp"]
        kv = case["kv"] if case["kv"] != [] else ctrl["kv"]
        n = len(
            scenario["reference"].get("amplitude")
            or scenario["reference"].get("goal")
            or scenario["reference"].get("final")
            or [0]
        )
        report = check_theorem1(kp, kv, case["alpha"], case["gamma"], n_joints=n, warn=False)
        out[name] = {
            "kp": kp,
            "kv": kv,
            "alpha": case["alpha"],
            "gamma": case["gamma"],
            **report.to_dict(),
        }
    return out


def run_study(scenario: dict[str, Any], out_dir: str | Path, quiet: bool = False) -> dict[str, Any]:
    """Run all cases, write every output (see module docs), return the metrics dict."""
    out = Path(out_dir)
    (out / "timeseries").mkdir(parents=True, exist_ok=True)
    results: dict[str, SimulationResult] = {}
    metrics: dict[str, Any] = {
        "scenario": scenario["scenario"]["name"],
        "source": scenario["source"],
        "versions": versions(),
        "theorem1": theorem1_for(scenario),
        "cases": {},
    }
    names = list(scenario["cases"])
    for i, name in enumerate(names, start=1):
        start = time.perf_counter()
        if not quiet:
            print(f"[{i}/{len(names)}] running case {name} ...", file=sys.stderr, flush=True)
        result = run_case(scenario, name)
        results[name] = result
        result.save(out / "timeseries", name)
        with_obs = scenario["cases"][name]["observer"] != "none"
        metrics["cases"][name] = case_metrics(result, with_obs)
        metrics["cases"][name]["wall_time_s"] = time.perf_counter() - start
        (out / "metrics.json").write_text(json.dumps(_clean(metrics), indent=2))
        if not quiet:
            state = "DIVERGED: " + str(result.error) if result.diverged else "ok"
            print(
                f"      {name}: {state} ({time.perf_counter() - start:.2f} s, {result.metadata.get('path')} path)",
                file=sys.stderr,
                flush=True,
            )
    labels = {k: c["label"] or k for k, c in scenario["cases"].items()}
    figures = {}
    # Fig. 2 compares the reference with and without the observer, as in the paper; the
    # printed-sign case has its own evidence in the report and would swamp the axes.
    plotted = {
        k: r
        for k, r in results.items()
        if not r.diverged and scenario["cases"][k].get("coupling_sign") != "printed"
    } or results
    figures["fig2"] = save_figure(
        joint_positions_figure(plotted, labels), out, "fig2_joint_positions"
    )
    observed = [
        k for k in results if scenario["cases"][k]["observer"] != "none" and not results[k].diverged
    ]
    if observed:
        main = observed[0]
        figures["fig3"] = save_figure(
            disturbance_figure(results[main], f"Disturbance tracking ({labels[main]})"),
            out,
            "fig3_disturbances",
        )
    write_report(out / "report.md", scenario, metrics, results, labels)
    return metrics
