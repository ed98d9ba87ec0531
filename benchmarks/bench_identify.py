"""Time to identify the real Panda log (`../shared/data/panda_excitation`), step by step.

    python benchmarks/bench_identify.py [--repeat 1]

The issue's protocol: ticks time base, fit on t < 14.61 s, 10 Hz zero-phase filter on q, q̇
and τ alike, every friction form (viscous + Coulomb, Stribeck, sigmoid). Rows:

- load the log; filter it and compute its regressor (Pinocchio, 19 306 samples);
- identify: structural base, data check, two-step WLS, the conic program (Clarabel), the
  Stribeck and sigmoid fits (target: load + filter + identify ≤ 30 s on 2 cores);
- what `ndob identify` adds: the reversed fit, a filter sweep over 5, 10, 20 Hz, the
  outputs (report, Parquet, URDF, friction table, figures).

Each row is measured twice, in child processes: with OpenBLAS's default threads, and with
`OPENBLAS_NUM_THREADS=1`. On this project's shared 2-core machine, when other processes
keep both cores busy, OpenBLAS's threads spin against them and the same LAPACK calls take
5–30 times longer; the two columns show how much. Then the held-out residual per joint
against the published model's. Skipped, saying why, where the data are absent.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

PUBLISHED = (0.36, 0.73, 0.32, 0.47, 0.15, 0.14, 0.07)


def child(repeat: int) -> None:
    """(in the child) time every step, best of `repeat`; print one JSON line."""
    import cvxpy  # noqa: F401  (imported before timing: its import alone takes ~1 s)

    from ndob.identify.filtering import FilterSpec, prepare
    from ndob.identify.fit import IdentifyOptions, identify
    from ndob.identify.parameters import layout_of
    from ndob.identify.regressor import regressor
    from ndob.identify.report import write_identify
    from ndob.identify.run import Split, run_identification
    from ndob.logs import data_dir, load_panda_excitation
    from ndob.models import load

    folder = data_dir() / "panda_excitation"
    model = load("panda")
    options = IdentifyOptions(forms=("viscous_coulomb", "stribeck", "sigmoid"))
    spec = FilterSpec(10.0, trim=0.0)
    best: dict[str, float] = {}
    result: dict[str, object] = {}
    for _ in range(repeat):
        times = {}
        start = time.perf_counter()
        log = load_panda_excitation(folder, time_base="ticks")
        times["load the log"] = time.perf_counter() - start
        start = time.perf_counter()
        signals = prepare(log, spec)
        matrix = regressor(model, signals, layout_of(model.pin_model), options.coulomb_epsilon)
        times["filter + regressor"] = time.perf_counter() - start
        start = time.perf_counter()
        fit = signals.time < 14.61
        identify(model, signals.select(fit), options, matrix[fit])
        times["identify (all friction forms)"] = time.perf_counter() - start
        times["load + filter + identify"] = sum(times.values())
        start = time.perf_counter()
        run = run_identification(
            log, model, Split(at=14.61, reverse=True), spec, options, (5.0, 10.0, 20.0)
        )
        with tempfile.TemporaryDirectory() as out:
            write_identify(run, out, "panda")
        times["ndob identify: + reverse, sweep, outputs"] = time.perf_counter() - start
        for k, v in times.items():
            best[k] = min(best.get(k, np.inf), v)
        result = {
            form: list(run.main.residual[(form, "held-out")]) for form in run.identification.forms
        }
    print(json.dumps({"times": best, "held": result}))


def _run(threads: str | None, repeat: int) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = threads
    out = subprocess.run(
        [sys.executable, __file__, "--child", "--repeat", str(repeat)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.repeat)
        return
    from ndob.logs import data_dir

    folder = data_dir() / "panda_excitation"
    if not folder.is_dir():
        print(f"identify, Panda log: skipped ({folder} is absent; set NDOB_DATA_DIR)")
        return
    default = _run(None, args.repeat)
    single = _run("1", args.repeat)
    print(
        f"{'Panda log, 19 306 samples, 7 joints':<44} {'default BLAS (s)':>17} {'1 thread (s)':>13}"
    )
    for step, seconds in default["times"].items():
        print(f"{step:<44} {seconds:17.2f} {single['times'][step]:13.2f}")
    total = default["times"]["load + filter + identify"]
    print(
        f"target: load + filter + identify ≤ 30 s ({'met' if total <= 30 else 'NOT met'} "
        f"with the default threads, {single['times']['load + filter + identify']:.1f} s with one)"
    )
    print(
        f"\n{'held-out RMS residual (N·m), t ≥ 14.61 s':<44} "
        + " ".join(f"{f'q{j}':>6}" for j in range(1, 8))
    )
    print(f"{'Gaz et al. 2019, published':<44} " + " ".join(f"{v:6.3f}" for v in PUBLISHED))
    for form, values in single["held"].items():
        print(f"{'ndob, ' + form:<44} " + " ".join(f"{v:6.3f}" for v in values))


if __name__ == "__main__":
    main()
