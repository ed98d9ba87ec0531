"""Run every benchmark script in this folder, one after the other: `python benchmarks/run.py`.

Each script prints its own table, every figure beside a baseline measured in the same run
(`bench_issue19.py`: issue 19's table against the commit before the work and a hand-written
loop). Pass names to run a subset, e.g. `python benchmarks/run.py fast mujoco`, and options
for the scripts after `--`, e.g. `python benchmarks/run.py issue19 -- --quick` (every
selected script is given them). `make bench BENCH="issue19 -- --quick"` does the same.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(arguments: list[str]) -> None:
    names, options = arguments, []
    if "--" in arguments:
        cut = arguments.index("--")
        names, options = arguments[:cut], arguments[cut + 1 :]
    scripts = sorted(HERE.glob("bench_*.py"))
    if names:
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in names]
    unknown = sorted(set(names) - {s.stem.removeprefix("bench_") for s in scripts})
    if unknown:
        raise SystemExit(f"no benchmark named {', '.join(unknown)}; see {HERE}/bench_*.py")
    argv = sys.argv
    for script in scripts:
        print(f"\n=== {script.name} ===", flush=True)
        sys.argv = [str(script), *options]  # each script parses its own options, not the names
        try:
            runpy.run_path(str(script), run_name="__main__")
        finally:
            sys.argv = argv


if __name__ == "__main__":
    main(sys.argv[1:])
