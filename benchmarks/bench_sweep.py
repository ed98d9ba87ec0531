"""Sweep overhead: the same N samples of the SCARA Monte Carlo through each executor, beside
the raw compiled batch kernel on the same samples in the same run.

    python benchmarks/bench_sweep.py [--samples 32] [--duration 5] [--workers N]

Rows (wall-clock seconds, best of `--repeat`):

- `raw batch`: `ndob.simulate_batch` over every (sample, case) loop at once, all cores,
  objects already built and packed (the floor);
- `build + pack`: making and packing those loops from the scenario (part of every
  executor's work);
- `local, 1 process`: `run_sweep(workers=1)`, chunks in this process;
- `local, N processes`: `run_sweep(workers=N)`, a spawned process pool;
- `dask LocalCluster N`: `run_sweep(executor="dask", dask_local=N)` on loopback.

Each sweep row starts from an empty output directory, so it includes writing the Parquet
parts and the consolidated table, and for the pools the start-up of the workers (imports,
loading numba's cached kernels).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ndob.scenario import build_case, bundled_scenario, load_scenario
from ndob.sweep import parse_design, run_sweep
from ndob.sweep.executors import cores
from ndob.sweep.samples import sample_scenario


def best_of(repeat: int, run: Callable[[], object]) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--workers", type=int, default=cores())
    parser.add_argument("--chunk", type=int, default=8, help="samples per chunk")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()

    from ndob.engine.spec import pack_loop
    from ndob.simulation import simulate_batch

    scenario = load_scenario(bundled_scenario("scara_montecarlo"))
    sweep = {**(scenario.sweep or {}), "keep_timeseries": [], "chunk_size": args.chunk}
    simulation = dataclasses.replace(scenario.simulation, duration=args.duration)
    scenario = dataclasses.replace(scenario, simulation=simulation, sweep=sweep)
    design = parse_design(scenario, args.samples)
    runs = design.n_samples * len(design.cases)

    def packed() -> list[Any]:
        items: list[Any] = []
        for i in range(design.n_samples):
            sc = sample_scenario(scenario, design, i)
            for case in design.cases:
                c = build_case(sc, case)
                items.append(pack_loop(c.plant, c.controller, c.reference, c.settings))
        return items

    items = packed()
    by_case = [items[k :: len(design.cases)] for k in range(len(design.cases))]
    for group in by_case:
        simulate_batch(group[:1])  # compile or load each loop before timing

    def run_raw() -> None:
        for group in by_case:
            simulate_batch(group, threads=cores())

    rows: list[tuple[str, float]] = [
        ("raw batch", best_of(args.repeat, run_raw)),
        ("build + pack", best_of(args.repeat, packed)),
    ]

    def sweep(label: str, **options: object) -> None:
        def once() -> None:
            with tempfile.TemporaryDirectory() as out:
                run_sweep(scenario, Path(out), samples=args.samples, quiet=True, **options)  # type: ignore[arg-type]

        rows.append((label, best_of(args.repeat, once)))

    sweep("local, 1 process", workers=1)
    sweep(f"local, {args.workers} processes", workers=args.workers)
    if not args.no_dask:
        sweep(f"dask LocalCluster {args.workers}", executor="dask", dask_local=args.workers)

    raw = rows[0][1]
    print(
        f"{design.n_samples} samples x {len(design.cases)} cases = {runs} runs of "
        f"{args.duration:g} s simulated, chunks of {args.chunk}, {cores()} cores"
    )
    print(f"{'':<24} {'wall [s]':>9} {'runs/s':>8} {'x raw':>7} {'overhead [s]':>13}")
    for k, (label, seconds) in enumerate(rows):
        overhead = f"{seconds - raw:13.2f}" if k >= 2 else f"{'':>13}"
        print(f"{label:<24} {seconds:9.2f} {runs / seconds:8.1f} {seconds / raw:7.2f} {overhead}")


if __name__ == "__main__":
    main()
