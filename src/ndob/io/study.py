"""Run every case of a scenario and write its outputs, one case at a time.

Each case's time series is written as soon as it finishes, so an interruption loses only
the case that was running. Outputs in the directory:

- `metrics.json`: `{"cases": {name: {...per-joint lists..., "diverged": bool}}, ...}`;
- `fig2_joint_positions.{png,svg}` and `fig3_disturbances.{png,svg}`;
- `timeseries/<case>.csv` and `.json` (each case's `SimulationResult`);
- `report.md`: figures, metrics table, Theorem 1 check and, when the scenario has a
  printed-sign case, the erratum with the evidence of the run; `report.html`: the same page,
  self-contained, its tables sortable (`ndob.io.html`).
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ndob.analysis.erratum import one_joint_spectral_abscissa
from ndob.analysis.metrics import compute_metrics
from ndob.controllers.theorem1 import check_theorem1
from ndob.errors import ConfigError, NdobError
from ndob.io.figures import (
    FIGURE_FORMATS,
    disturbance_figure,
    joint_positions_figure,
    save_figure,
)
from ndob.io.files import OutputFolder
from ndob.io.html import write_html
from ndob.io.report import write_report
from ndob.results import SimulationResult
from ndob.scenario.build import Case, build_case, run_built
from ndob.scenario.spec import Scenario
from ndob.simulation.run import compile_ahead

#: The erratum check's one-joint inertia: the size of the SCARA's p5 (NOTES.md §1).
ERRATUM_INERTIA = 0.06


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
    """The metrics of one case's run as `metrics.json` records them, with whether it
    diverged, its error, the path it took and why, and its observer."""
    m = compute_metrics(result).to_dict(with_observer=with_observer)
    out: dict[str, Any] = dict(m)
    out["diverged"] = bool(result.diverged)
    out["error"] = result.error
    out["path"] = result.metadata.get("path")
    out["path_reason"] = result.metadata.get("path_reason")
    out["observer"] = result.metadata.get("observer")
    return out


def _uniform(gain: Any) -> float | None:
    """A gain that is the same number on every joint, as that number; else None."""
    if isinstance(gain, int | float):
        return float(gain)
    arr = np.asarray(gain, dtype=float)
    if arr.ndim == 1 and arr.size and np.all(arr == arr[0]):
        return float(arr[0])
    if arr.ndim == 2 and np.allclose(arr, arr[0, 0] * np.eye(arr.shape[0])):
        return float(arr[0, 0])
    return None


def theorem1_for(scenario: Scenario, n_joints: int) -> dict[str, Any]:
    """Theorem 1's report for every case with the paper's observer, with its own gains.

    Also the one-joint erratum check (`ndob.analysis.erratum`) at the inertia of the SCARA's
    p5 for both coupling signs, when the case's K_p and K_v are the same on every joint.
    """
    out = {}
    for name, case in scenario.cases.items():
        if case.observer.kind != "paper":
            continue
        kp, kv = scenario.gains(name)
        alpha, gamma = case.observer.keys["alpha"], case.observer.keys["gamma"]
        try:
            report = check_theorem1(kp, kv, alpha, gamma, n_joints=n_joints, warn=False)
        except NdobError as exc:
            raise ConfigError(f"{scenario.source} [cases.{name}]: {exc}") from None
        entry: dict[str, Any] = {
            "kp": kp,
            "kv": kv,
            "alpha": alpha,
            "gamma": gamma,
            **report.to_dict(),
        }
        kp1, kv1 = _uniform(kp), _uniform(kv)
        if kp1 is not None and kv1 is not None:
            entry["one_joint_spectral_abscissa"] = {
                "inertia": ERRATUM_INERTIA,
                "printed": one_joint_spectral_abscissa(
                    ERRATUM_INERTIA, kp1, kv1, alpha, gamma, True
                ),
                "corrected": one_joint_spectral_abscissa(
                    ERRATUM_INERTIA, kp1, kv1, alpha, gamma, False
                ),
            }
        out[name] = entry
    return out


FIG2, FIG3 = "fig2_joint_positions", "fig3_disturbances"
#: The names `run_study` writes in its output folder (each refused up front if a link).
WRITES = (
    "report.md",
    "report.html",
    "metrics.json",
    "timeseries",
    *(f"{stem}.{fmt}" for stem in (FIG2, FIG3) for fmt in FIGURE_FORMATS),
)


def _write_metrics(out: OutputFolder, metrics: dict[str, Any]) -> None:
    out.write_text("metrics.json", json.dumps(_clean(metrics), indent=2))


def run_study(scenario: Scenario, out_dir: str | Path, quiet: bool = False) -> dict[str, Any]:
    """Run all cases, write every output (see module docs), return the metrics dict.

    Every case is built (and so validated) once, before the first one runs, and the output
    folder is locked for the duration: a second `ndob run` on it fails at once.
    """
    names = list(scenario.cases)
    cases = {name: build_case(scenario, name) for name in names}
    out = OutputFolder.create(out_dir)
    out.refuse_links(WRITES)  # before the compile: a refusal should not wait for it
    compile_ahead(
        [
            (c.plant, c.controller, c.reference, c.settings)
            for c in cases.values()
            if c.path != "python" and c.mode == "sampled"
        ]
    )
    n_joints = next(iter(cases.values())).plant.model.n_joints
    with out.lock("run"):
        series = out.sub("timeseries")
        out.remove_stale_temporaries()
        series.remove_stale_temporaries()
        return _run_cases(scenario, cases, out, series, n_joints, quiet)


def _run_cases(
    scenario: Scenario,
    cases: dict[str, Case],
    out: OutputFolder,
    series: OutputFolder,
    n_joints: int,
    quiet: bool,
) -> dict[str, Any]:
    results: dict[str, SimulationResult] = {}
    metrics: dict[str, Any] = {
        "scenario": scenario.name,
        "source": scenario.source,
        "versions": versions(),
        "theorem1": theorem1_for(scenario, n_joints),
        "cases": {},
    }
    names = list(cases)
    for i, name in enumerate(names, start=1):
        start = time.perf_counter()
        if not quiet:
            print(f"[{i}/{len(names)}] running case {name} ...", file=sys.stderr, flush=True)
        result = run_built(cases[name])
        results[name] = result
        result.save(series, name)
        with_obs = scenario.cases[name].observer.kind != "none"
        metrics["cases"][name] = case_metrics(result, with_obs)
        metrics["cases"][name]["wall_time_s"] = time.perf_counter() - start
        _write_metrics(out, metrics)
        if not quiet:
            state = "DIVERGED: " + str(result.error) if result.diverged else "ok"
            print(
                f"      {name}: {state} ({time.perf_counter() - start:.2f} s, {result.metadata.get('path')} path)",
                file=sys.stderr,
                flush=True,
            )
    labels = {k: c.label or k for k, c in scenario.cases.items()}
    # Fig. 2 compares the reference with and without the observer, as in the paper; the
    # printed-sign case has its own evidence in the report and would swamp the axes.
    plotted = {
        k: r
        for k, r in results.items()
        if not r.diverged and scenario.cases[k].observer.keys.get("coupling_sign") != "printed"
    } or results
    save_figure(joint_positions_figure(plotted, labels), out, FIG2)
    observed = [
        k for k in results if scenario.cases[k].observer.kind != "none" and not results[k].diverged
    ]
    if observed:
        main = observed[0]
        save_figure(
            disturbance_figure(results[main], f"Disturbance tracking ({labels[main]})"),
            out,
            FIG3,
        )
    write_report(out.file("report.md"), scenario, metrics, results, labels)
    write_html(out.file("report.md"))
    return metrics
