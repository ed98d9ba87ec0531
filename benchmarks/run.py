"""Run every benchmark script in this folder, one after the other: `python benchmarks/run.py`.

Each script prints its own table, every figure beside a baseline measured in the same run.
Pass names to run a subset, e.g. `python benchmarks/run.py fast mujoco`.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(names: list[str]) -> None:
    scripts = sorted(HERE.glob("bench_*.py"))
    if names:
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in names]
    for script in scripts:
        print(f"\n=== {script.name} ===", flush=True)
        runpy.run_path(str(script), run_name="__main__")


if __name__ == "__main__":
    main(sys.argv[1:])
