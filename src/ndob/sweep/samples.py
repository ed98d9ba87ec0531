"""Sample i of a design: its generator, its values, its scenario, its table rows.

Everything here is a pure function of (scenario, design, i), which is what lets any
sample be rerun alone (`rerun_sample`) and lets any executor run any chunk:

    rng_i = Generator(PCG64(SeedSequence(seed).spawn(N)[i]))

computed directly as `SeedSequence(seed, spawn_key=(i,))` (the same object `spawn`
returns, without making the N − 1 others).

Rows are evaluated in parallel by the compiled batch (`ndob.simulate_batch`) whenever a
case compiles and `[simulation] path` is not "python"; otherwise by `run_case` and
`compute_metrics`. Both give the metrics of `ndob.analysis.metrics` (up to round-off, the
batch summing on the fly), and a sample always takes the same route, so a rerun matches
its row exactly.
"""

from __future__ import annotations

import contextlib
import copy
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ndob.analysis.metrics import METRIC_NAMES, compute_metrics
from ndob.errors import ConfigError, NdobError
from ndob.results import SimulationResult
from ndob.scenario.build import build_case, run_case
from ndob.scenario.spec import Scenario
from ndob.sweep.design import Design, get_path, parse_design, revalidate, set_path

METRICS = METRIC_NAMES
Row = dict[str, Any]
#: One batch kernel at a time per process: a Dask worker with several threads would
#: otherwise run several parallel kernels at once, each wanting every core.
_KERNEL_LOCK = threading.Lock()


def sample_generator(design: Design, i: int) -> np.random.Generator:
    """The generator of sample i: that of `SeedSequence(design.seed).spawn(N)[i]`."""
    return np.random.default_rng(np.random.SeedSequence(design.seed, spawn_key=(i,)))


def sample_draws(design: Design, i: int) -> dict[str, Any]:
    """What sample i draws, per parameter path, in the order the parameters are written."""
    rng = sample_generator(design, i)
    return {p.path: p.draw(rng) for p in design.parameters}


def sample_values(design: Design, i: int) -> dict[str, Any]:
    """The parameter columns of sample i's rows (grid values, then draws)."""
    out: dict[str, Any] = {}
    for axis in design.grid:
        value = design.grid_point(i)[axis.path]
        out.update(zip(axis.columns(), value if isinstance(value, list) else [value], strict=True))
    draws = sample_draws(design, i)
    for p in design.parameters:
        drawn = draws[p.path]
        out.update(zip(p.columns(), drawn if isinstance(drawn, list) else [drawn], strict=True))
    return out


def sample_scenario(scenario: Scenario, design: Design, i: int) -> Scenario:
    """The scenario of sample i, validated again (raises `ConfigError` for a bad value)."""
    base = scenario.to_dict()
    out = copy.deepcopy(base)
    for path, value in design.grid_point(i).items():
        set_path(out, path, copy.deepcopy(value))
    draws = sample_draws(design, i)
    for p in design.parameters:
        drawn = draws[p.path]
        if p.scale:
            nominal = get_path(base, p.path)
            product = np.asarray(nominal, dtype=float) * np.asarray(drawn, dtype=float)
            drawn = product.tolist()
        set_path(out, p.path, drawn)
    return revalidate(out)


def metric_columns(joint_names: Sequence[str]) -> list[str]:
    """`steady_state_error_q1`, ... : one column per metric and joint."""
    return [f"{m}_{j}" for m in METRICS for j in joint_names]


def _metric_values(metrics: dict[str, Any], joint_names: Sequence[str]) -> dict[str, float]:
    return {f"{m}_{j}": float(metrics[m][k]) for m in METRICS for k, j in enumerate(joint_names)}


def _failed_values(joint_names: Sequence[str]) -> dict[str, float]:
    return dict.fromkeys(metric_columns(joint_names), float("nan"))


@dataclass(frozen=True)
class ChunkTask:
    """A chunk of samples to evaluate: plain, picklable data for any executor."""

    scenario: Scenario
    design: Design
    indices: tuple[int, ...]
    joint_names: tuple[str, ...]
    threads: int | None = None


@dataclass(frozen=True)
class ChunkResult:
    """The rows of a chunk (every case of every sample) and its kept time series."""

    indices: tuple[int, ...]
    rows: list[Row]
    timeseries: dict[tuple[int, str], SimulationResult] = field(default_factory=dict)
    seconds: float = 0.0


def _compiled_item(scenario: Scenario, case_name: str) -> Any:
    """The packed loop of a case, or None when it must take the Python route."""
    from ndob.engine.spec import pack_loop
    from ndob.simulation.plant import RigidBodyPlant

    sim = scenario.simulation
    if sim.path == "python" or sim.mode != "sampled":
        return None
    case = build_case(scenario, case_name)
    spec = pack_loop(case.plant, case.controller, case.reference, case.settings, unstable="run")
    plant = case.plant
    why = spec.compiled_reason()
    if why is None and not (isinstance(plant, RigidBodyPlant) and plant.integrator == "rk4"):
        why = "the plant is integrated from Python (MuJoCo or solve_ivp)"
    if why is not None:
        if sim.path == "compiled":
            raise ConfigError(f"the compiled path cannot run case {case_name!r}: {why}")
        return None
    return spec


def evaluate_chunk(task: ChunkTask) -> ChunkResult:
    """Rows of every (sample, case) of the chunk; failures become rows, never exceptions."""
    start = time.perf_counter()
    design, names = task.design, task.joint_names
    rows: dict[tuple[int, str], Row] = {}
    batch: list[tuple[int, str, Any]] = []
    scenarios: dict[int, Scenario] = {}
    for i in task.indices:
        base: Row = {"sample": i, **sample_values(design, i)}
        try:
            scenarios[i] = sample_scenario(task.scenario, design, i)
        except NdobError as exc:
            for case in design.cases:
                rows[i, case] = _row(base, case, _failed_values(names), False, str(exc), None)
            continue
        for case in design.cases:
            try:
                item = _compiled_item(scenarios[i], case)
                if item is not None:
                    batch.append((i, case, item))
                    rows[i, case] = base
                    continue
                result = run_case(scenarios[i], case)
                values = _metric_values(compute_metrics(result).to_dict(), names)
                path = _path_label(result.metadata)
                rows[i, case] = _row(base, case, values, result.diverged, result.error, path)
            except NdobError as exc:
                rows[i, case] = _row(base, case, _failed_values(names), False, str(exc), None)
    if batch:
        _run_batch(batch, rows, scenarios, names, task.threads)
    timeseries = {}
    for i in task.indices:
        for case in design.cases if i in design.keep_timeseries and i in scenarios else ():
            with contextlib.suppress(NdobError):  # its row already holds the error
                timeseries[i, case] = run_case(scenarios[i], case)
    ordered = [rows[i, case] for i in task.indices for case in design.cases]
    return ChunkResult(task.indices, ordered, timeseries, time.perf_counter() - start)


def _run_batch(
    batch: list[tuple[int, str, Any]],
    rows: dict[tuple[int, str], Row],
    scenarios: dict[int, Scenario],
    names: tuple[str, ...],
    threads: int | None,
) -> None:
    """Run the packed loops, grouped by (joints, control periods) as a batch needs."""
    from ndob.simulation.run import simulate_batch

    groups: dict[tuple[int, int], list[tuple[int, str, Any]]] = {}
    for entry in batch:
        groups.setdefault((entry[2].n_joints, entry[2].steps), []).append(entry)
    for group in groups.values():
        with _KERNEL_LOCK:
            metrics = simulate_batch([item for _, _, item in group], threads=threads).to_dicts()
        for (i, case, _), m in zip(group, metrics, strict=True):
            values = _metric_values(m, names)
            rows[i, case] = _row(
                rows[i, case], case, values, bool(m["diverged"]), m["error"], "compiled"
            )


def _path_label(metadata: dict[str, Any]) -> str:
    """How a run was computed: "compiled", "python", or a Python-driven plant's label."""
    return str(metadata.get("path", "python"))


def _row(
    base: Row,
    case: str,
    metrics: dict[str, float],
    diverged: bool,
    error: str | None,
    path: str | None,
) -> Row:
    """One table row; `path` says how it was computed (None: it failed before running)."""
    params = {k: v for k, v in base.items() if k != "sample"}
    return {
        "sample": base["sample"],
        "case": case,
        **params,
        **metrics,
        "diverged": diverged,
        "error": error,
        "path": path,
    }


def nominal_joint_names(scenario: Scenario, design: Design) -> tuple[str, ...]:
    """Joint names of the nominal plant; building every case also checks the scenario once."""
    names: tuple[str, ...] = ()
    for case in design.cases:
        names = tuple(build_case(scenario, case).plant.model.joint_names)
    return names


def as_scenario(scenario_or_path: Scenario | str | Path) -> Scenario:
    """A loaded scenario as it is; a path loaded."""
    if isinstance(scenario_or_path, Scenario):
        return scenario_or_path
    from ndob.scenario import load_scenario

    return load_scenario(scenario_or_path)


def rerun_sample(
    scenario: Scenario | str | Path, i: int, samples: int | None = None
) -> dict[str, Row]:
    """Sample i evaluated alone: {case: row}, the same numbers as its rows of the table.

    `samples` is the sweep's sample count when it was overridden (`--samples`); it only
    matters for the range check, sample i's values do not depend on it.
    """
    sc = as_scenario(scenario)
    design = parse_design(sc, samples)
    if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < design.n_samples:
        raise ConfigError(f"sample {i!r} is not in 0..{design.n_samples - 1}")
    names = nominal_joint_names(sc, design)
    alone = replace(design, keep_timeseries=())
    result = evaluate_chunk(ChunkTask(sc, alone, (i,), names))
    return {row["case"]: row for row in result.rows}
