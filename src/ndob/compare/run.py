"""`run_compare`: every method on every sample of a `[compare]` design, resumable.

Built on the sweep machinery (`ndob.sweep`): the same output layout and store
(`OUT/table/part-*.parquet`, `OUT/results.parquet`, `OUT/sweep.json` with the design's
fingerprint, a lock), the same executors (a local process pool or Dask), so an interrupted
comparison resumes where it stopped and a changed design is refused. A row is one (sample,
method): the sample's columns (case, noise level, seed, bandwidth, trade-off flag), the
metrics of `ndob.compare.metrics`, `diverged`, `error` and `path`. A store written before
a metric was added (its part files lack that column) is resumed with the column filled
with NaN in those parts (`upgrade_parts`).

Every run is `ndob.simulate` on the compiled path when it can (one structure per method:
cases are padded with neutral terms, see `ndob.compare.design`); the structures are
compiled side by side before the samples run (`compile_ahead`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import pandas as pd
import pyarrow as pa

from ndob.compare.design import CompareDesign, Method, Sample, fingerprint, parse_design
from ndob.compare.metrics import failed_metrics, run_metrics
from ndob.compare.runs import build_run, table_schema
from ndob.errors import NdobError
from ndob.scenario.spec import Scenario

Row = dict[str, Any]
SAMPLE_COLUMNS = ("disturbance", "noise", "seed", "bandwidth", "tradeoff", "observer", "law")


def evaluate(scenario: Scenario, design: CompareDesign, sample: Sample, method: Method) -> Row:
    """One row: the run's metrics, or its error."""
    from ndob.scenario.build import run_built

    row: Row = {
        "sample": sample.index,
        "case": method.name,
        "disturbance": sample.case,
        "noise": sample.noise,
        "seed": sample.seed,
        "bandwidth": sample.bandwidth,
        "tradeoff": sample.tradeoff,
        "observer": method.observer,
        "law": method.law,
    }
    try:
        _, case = build_run(scenario, design, sample, method)
        result = run_built(case)
    except NdobError as exc:
        return {**row, **failed_metrics(), "diverged": False, "error": str(exc), "path": None}
    case_spec = design.case(sample.case)
    steps = [term["time"] for term in case_spec.terms if term["kind"] == "step"]
    metrics = run_metrics(
        result,
        design.settle,
        steps[0] if steps else None,
        design.detector,
        case_spec.collisions,
        design.detection_window,
    )
    path = str(result.metadata.get("path", "python"))
    return {**row, **metrics, "diverged": result.diverged, "error": result.error, "path": path}


# ----------------------------------------------------------------------------- chunks


@dataclass(frozen=True)
class CompareTask:
    scenario: Scenario
    design: CompareDesign
    indices: tuple[int, ...]
    threads: int | None = None


@dataclass(frozen=True)
class CompareResult:
    indices: tuple[int, ...]
    rows: list[Row]
    seconds: float = 0.0
    timeseries: dict[Any, Any] = field(default_factory=dict)


def evaluate_task(task: CompareTask) -> CompareResult:
    """Every method on every sample of the task (failures are rows, never exceptions)."""
    start = time.perf_counter()
    samples = task.design.samples()
    rows = [
        evaluate(task.scenario, task.design, samples[i], m)
        for i in task.indices
        for m in task.design.methods
    ]
    return CompareResult(task.indices, rows, time.perf_counter() - start)


def _compile(scenario: Scenario, design: CompareDesign) -> None:
    """Compile every loop structure the design needs side by side, before any worker starts
    (one sample of each case for each method; `compile_ahead` keeps the distinct ones)."""
    from ndob.simulation.run import compile_ahead

    firsts: dict[str, Sample] = {}
    for sample in design.samples():
        firsts.setdefault(sample.case, sample)
    loops = []
    for sample in firsts.values():
        for method in design.methods:
            try:
                _, case = build_run(scenario, design, sample, method)
            except NdobError:
                continue  # reported by its rows
            loops.append((case.plant, case.controller, case.reference, case.settings))
    compile_ahead(loops)


def upgrade_parts(store: Any) -> int:
    """Rewrite the store's part files that lack columns of its schema (metrics added since
    they were written) with those columns null (NaN); returns how many were rewritten."""
    import pyarrow.parquet as pq

    count = 0
    for part in store.parts():
        try:
            names = set(pq.read_schema(part).names)
        except (pa.ArrowInvalid, OSError):
            continue  # the store sets unreadable parts aside when it reads them
        missing = [f for f in store.schema if f.name not in names]
        if not missing:
            continue
        table = pq.read_table(part)
        for f in missing:
            table = table.append_column(f, pa.nulls(len(table), f.type))
        store.rewrite_part(part, table.select(store.schema.names).cast(store.schema))
        count += 1
    return count


def _check_detection(scenario: Scenario, design: CompareDesign) -> None:
    """Per-joint detection thresholds must have one entry or one per joint of the robot."""
    from ndob.errors import ConfigError

    theta = design.detector.threshold if design.detector is not None else None
    if not isinstance(theta, tuple):
        return
    try:
        _, case = build_run(scenario, design, design.samples()[0], design.methods[0])
    except NdobError:
        return  # the rows report why the method cannot be built
    n = case.plant.model.n_joints
    if len(theta) != n:
        raise ConfigError(
            f"{scenario.source} [compare]: 'detection_threshold' has "
            f"{len(theta)} entries but the robot has {n} joints; give {n} numbers or one"
        )


def run_compare(
    scenario_or_path: Scenario | str | Path,
    out_dir: str | Path,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    quiet: bool = False,
    stream: TextIO | None = None,
) -> pd.DataFrame:
    """Run (or resume) the scenario's comparison into `out_dir`; return the table."""
    from ndob.sweep.executors import make_executor
    from ndob.sweep.progress import Progress
    from ndob.sweep.samples import as_scenario
    from ndob.sweep.store import SweepStore

    scenario = as_scenario(scenario_or_path)
    design = parse_design(scenario)  # refuses a table too large for memory (check_memory)
    _check_detection(scenario, design)
    samples = design.samples()
    store = SweepStore(out_dir, table_schema())
    runner = make_executor(executor, workers, scheduler, dask_local)
    with store.locked():
        header = {
            "kind": "compare",
            "scenario": scenario.name,
            "source": scenario.source,
            "methods": list(design.method_names),
            "columns": store.schema.names,
        }
        meta = store.open(fingerprint(scenario, design), header)
        if upgrade_parts(store):
            meta["columns"] = store.schema.names
        meta.update(samples=len(samples))
        done = store.done_samples(design.method_names)
        todo = [s.index for s in samples if s.index not in done]
        run = store.start_run(meta, {**runner.describe(), "samples": len(samples)})
        progress = Progress(len(samples), len(samples) - len(todo), quiet, stream or sys.stderr)
        if todo:
            _compile(scenario, design)
        size = design.chunk_size
        tasks = [
            CompareTask(scenario, design, tuple(todo[k : k + size]))
            for k in range(0, len(todo), size)
        ]
        computed = 0
        if tasks:
            with runner:
                for result in runner.run(tasks, evaluate_task):
                    store.write_part(result.rows)
                    computed += len(result.indices)
                    progress.update(len(result.indices))
        progress.close()
        table = store.consolidate(len(samples), design.method_names)
        store.finish_run(meta, run, computed)
    return table
