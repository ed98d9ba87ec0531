"""`run_sweep`: one call from a scenario with a `[sweep]` section to the results table.

    table = run_sweep("scenarios/scara_montecarlo.toml", "out/mc")             # all cores
    table = run_sweep(scenario, "out/mc", executor="dask", dask_local=4)        # Dask
    table = run_sweep(scenario, "out/mc", executor="dask", scheduler="tcp://10.0.0.5:8786")

A rerun with the same output directory resumes: finished samples are read back, only the
rest is computed (see `ndob.sweep.store`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

import pandas as pd

from ndob.errors import NdobError
from ndob.scenario.spec import Scenario
from ndob.sweep.design import Design, check_memory, fingerprint, parse_design
from ndob.sweep.executors import make_executor
from ndob.sweep.progress import Progress
from ndob.sweep.samples import (
    ChunkTask,
    as_scenario,
    metric_columns,
    nominal_joint_names,
    sample_scenario,
)
from ndob.sweep.store import SweepStore, table_schema


def chunk_tasks(
    scenario: Scenario, design: Design, todo: list[int], names: tuple[str, ...]
) -> list[ChunkTask]:
    """The samples still to run, in chunks of `design.chunk_size`."""
    size = design.chunk_size
    return [
        ChunkTask(scenario, design, tuple(todo[k : k + size]), names)
        for k in range(0, len(todo), size)
    ]


def _fill_missing_timeseries(store: SweepStore, scenario: Scenario, design: Design) -> None:
    """Kept samples whose time series are missing (keep list changed on a resume)."""
    from ndob.scenario.build import run_case

    for i in design.keep_timeseries:
        for case in design.cases:
            if not store.has_timeseries(i, case):
                try:
                    store.write_timeseries(
                        i, case, run_case(sample_scenario(scenario, design, i), case)
                    )
                except NdobError as exc:  # a bad sample has rows with its error, no series
                    print(f"ndob sweep: no time series for sample {i} ({exc})", file=sys.stderr)


def run_sweep(
    scenario_or_path: Scenario | str | Path,
    out_dir: str | Path,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    samples: int | None = None,
    quiet: bool = False,
    stream: TextIO | None = None,
) -> pd.DataFrame:
    """Run (or resume) the scenario's sweep into `out_dir`; return the consolidated table.

    - `executor`: "local" (a process pool of `workers`, default all cores) or "dask"
      (`scheduler="tcp://host:port"`, or `dask_local=N` workers on loopback);
    - `samples`: overrides `[sweep] samples` (draws per grid point);
    - `quiet`: no progress on `stream` (default stderr).

    One row per (sample, case); a diverged or invalid sample is a row with `diverged` or
    `error` set, never an exception. Raises `ConfigError` for a bad design, or when
    `out_dir` holds a sweep of another design.
    """
    scenario = as_scenario(scenario_or_path)
    design = parse_design(scenario, samples)
    names = nominal_joint_names(scenario, design)
    check_memory(design, f"{scenario.source} [sweep]", len(metric_columns(names)))
    store = SweepStore(out_dir, table_schema(design, names))
    runner = make_executor(executor, workers, scheduler, dask_local)
    with store.locked():
        header = {
            "scenario": scenario.name,
            "source": scenario.source,
            "design": design.identity(),
            "joint_names": list(names),
            "columns": store.schema.names,
        }
        meta = store.open(fingerprint(scenario, design), header)
        meta.update(samples=design.n_samples, keep_timeseries=list(design.keep_timeseries))
        done = store.done_samples(design.cases)
        todo = [i for i in range(design.n_samples) if i not in done]
        already = design.n_samples - len(todo)
        run = store.start_run(
            meta, {**runner.describe(), "samples": design.n_samples, "reused_samples": already}
        )
        progress = Progress(design.n_samples, already, quiet, stream)
        computed = 0
        tasks = chunk_tasks(scenario, design, todo, names)
        if tasks:
            with runner:
                for result in runner.run(tasks):
                    # Series first: a part on disk means its chunk's series are there too.
                    for (i, case), series in result.timeseries.items():
                        store.write_timeseries(i, case, series)
                    store.write_part(result.rows)
                    computed += len(result.indices)
                    progress.update(len(result.indices))
        progress.close()
        _fill_missing_timeseries(store, scenario, design)
        table = store.consolidate(design.n_samples, design.cases)
        store.finish_run(meta, run, computed)
    return table
