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
    unknown = sorted(set(names) - {s.stem.removeprefix("bench_") for s in scripts})
    if unknown:
        raise SystemExit(f"no benchmark named {', '.join(unknown)}; see {HERE}/bench_*.py")
    argv = sys.argv
    for script in scripts:
        print(f"\n=== {script.name} ===", flush=True)
        sys.argv = [str(script)]  # each script parses its own options, not these names
        try:
            runpy.run_path(str(script), run_name="__main__")
        finally:
            sys.argv = argv


if __name__ == "__main__":
    main(sys.argv[1:])
