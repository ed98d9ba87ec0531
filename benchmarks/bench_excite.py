"""Time to design an excitation for the Panda (7 joints, 5 harmonics), `ndob excite`'s work.

    python benchmarks/bench_excite.py [--restarts 4]

Rows: the whole design (`design_excitation`, Panda's URDF limits, Franka's acceleration
limits, margin 0.1, 0.1 Hz, 60 instants per period) with one restart and with
`--restarts`; the condition number reached beside a random feasible start's. Baseline in
the same run: the cost of one gradient of the search's objective by its chain rule against
finite differences of the objective (what L-BFGS-B would do without it), on the same
problem, best of 3.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ndob.identify.excite import design_excitation, joint_limits
from ndob.identify.excite.search import _problem
from ndob.identify.threads import single_blas_thread
from ndob.models import load

ACCELERATION = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)  # Franka's published limits, rad/s²


def _design(restarts: int):  # type: ignore[no-untyped-def]
    return design_excitation(
        load("panda"),
        harmonics=5,
        base_frequency=0.1,
        acceleration_limits=ACCELERATION,
        margin=0.1,
        offset="middle",
        seed=1,
        restarts=restarts,
    )


def _gradient_costs() -> tuple[float, float]:
    panda = load("panda")
    limits = joint_limits(panda, ACCELERATION, 0.1)
    settings = {
        "harmonics": 5,
        "base_frequency": 0.1,
        "samples_per_period": 60,
        "seed": 1,
        "joint_terms": ("viscous", "coulomb", "offset", "armature"),
    }
    problem = _problem(panda, limits, (limits.lower + limits.upper) / 2, settings)
    x = np.random.default_rng(0).standard_normal(7 * 8)
    chain, finite = [], []
    with single_blas_thread():
        for _ in range(3):
            start = time.perf_counter()
            problem.objective(x, 32.0, 0.05)
            chain.append(time.perf_counter() - start)
            start = time.perf_counter()
            f0 = problem.objective(x, 32.0, 0.05, gradient=False)[0]
            for i in range(x.size):  # forward differences, one objective per variable
                e = np.zeros_like(x)
                e[i] = 1e-7
                problem.objective(x + e, 32.0, 0.05, gradient=False)[0] - f0
            finite.append(time.perf_counter() - start)
    return min(chain), min(finite)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--restarts", type=int, default=4)
    args = parser.parse_args()
    rows = []
    for restarts in sorted({1, args.restarts}):
        start = time.perf_counter()
        result = _design(restarts)
        rows.append((restarts, time.perf_counter() - start, result))
    chain, finite = _gradient_costs()
    print("| Panda, 5 harmonics | restarts | seconds | cond | random start's cond |")
    print("|---|---|---|---|---|")
    for restarts, seconds, result in rows:
        print(
            f"| design_excitation | {restarts} | {seconds:.1f} | {result.condition_number:.4g} "
            f"| {result.initial_condition_number:.4g} |"
        )
    print()
    print("| one gradient of the search's objective | ms |")
    print("|---|---|")
    print(f"| chain rule (ndob) | {1e3 * chain:.1f} |")
    print(f"| finite differences (baseline, 56 variables) | {1e3 * finite:.1f} |")


if __name__ == "__main__":
    main()
