"""The bundled SCARA comparison (`ndob compare scenarios/compare_scara.toml`), end to end.

Rows (wall time, this machine's cores; `--quick` uses one seed and no trade-off curve):

- `compare, cold`: the command with empty kernel and numba cache folders (every method's
  loop structure compiled, side by side, before the samples run);
- `compare, warm`: the same command again into a fresh output folder (structures cached);
- baseline: the same runs (every method on every sample) as plain `ndob.simulate` calls
  in one process, warm: what the harness costs on top of the simulations it must do.

    python benchmarks/bench_compare.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "compare_scara.toml"


def _command(scenario: Path, out: Path, env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "ndob", "compare", str(scenario), "--out", str(out), "--quiet"],
        check=True,
        env=env,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def _serial(scenario: Path) -> tuple[float, int]:
    from ndob.compare.design import parse_design
    from ndob.compare.run import build_run
    from ndob.errors import SimulationDiverged
    from ndob.scenario import load_scenario
    from ndob.simulation.run import simulate

    sc = load_scenario(scenario)
    design = parse_design(sc)
    runs = [build_run(sc, design, s, m)[1] for s in design.samples() for m in design.methods]
    start = time.perf_counter()
    for case in runs:
        try:
            simulate(case.plant, case.controller, case.reference, case.settings, unstable="run")
        except SimulationDiverged:
            pass
    return time.perf_counter() - start, len(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one seed, no trade-off curve")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scratch = Path(tmp)
        scenario = SCENARIO
        if args.quick:
            text = SCENARIO.read_text().replace("seeds = 3", "seeds = 1")
            text = text.replace("tradeoff_bandwidths = [5.0, 10.0, 20.0, 40.0, 80.0]", "")
            scenario = scratch / "compare_scara.toml"
            scenario.write_text(text)
        env = dict(os.environ)
        env.update(NDOB_KERNEL_DIR=str(scratch / "kernels"), NUMBA_CACHE_DIR=str(scratch / "numba"))
        cold = _command(scenario, scratch / "cold", env)
        warm = _command(scenario, scratch / "warm", env)
        os.environ.update(
            NDOB_KERNEL_DIR=env["NDOB_KERNEL_DIR"], NUMBA_CACHE_DIR=env["NUMBA_CACHE_DIR"]
        )
        serial, count = _serial(scenario)
    print(f"{'':24}{'seconds':>10}{'baseline':>10}{'ratio':>8}  note")
    print(
        f"{'compare, cold':24}{cold:10.1f}{serial:10.1f}{cold / serial:8.2f}  {count} runs; baseline: them as serial simulate calls, warm"
    )
    print(
        f"{'compare, warm':24}{warm:10.1f}{serial:10.1f}{warm / serial:8.2f}  {os.cpu_count()} cores"
    )


if __name__ == "__main__":
    main()
