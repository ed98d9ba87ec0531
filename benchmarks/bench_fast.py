"""The compiled fast path (`ndob.fast`) beside the Python path, measured in the same run.

    python benchmarks/bench_fast.py [--duration 10] [--samples 1,100,1000,10000]
                                    [--fine-samples 1,100,1000] [--generic-max 1000]
                                    [--paper-samples 10000] [--quick]

Scenario: the paper's (SCARA, Stribeck friction with the exact sgn, payload 10 N → 5 N at
7 s, square waves [0.5, 0.5, 0.1, 0.5] with period 10 s, computed torque K_p = 16,
K_v = 6, the corrected observer α = γ = 10), control period 1 ms.

(a) One simulation of `--duration` seconds, warm (kernels compiled or loaded from disk
    beforehand): the compiled path with the kernel generated for this structure
    ("specialized", `ndob.fast.specialize`) and with the generic kernel (best of 5 each),
    the Python path, and the Python loop with the plant integrated by `solve_ivp` (DOP853,
    rtol 1e-10). The `solve_ivp` loop is timed on two 0.5 s pieces (the first half second,
    quiet, and a half second right after a square-wave edge, started on the other level)
    and extrapolated per simulated second from their mean; the Python path at the finer
    plant step is timed on 2 s and extrapolated.
(b) Monte Carlo through `run_batch_arrays`: N robots with random payloads (W₁ ∈ [5, 15] N,
    W₂ ∈ [2.5, 7.5] N) and friction scaled by a factor in [0.5, 1.5], `--duration` seconds
    each, on one thread and on all of numba's threads, in the specialised kernel and (for
    N ≤ `--generic-max`) the generic one. Lowering and stacking (Python) is timed apart as
    "setup". Each row gives its cost relative to the generic kernel at the same N and
    threads (or, beyond `--generic-max`, to the largest generic row with those threads)
    and to the Python path.
(c) `--paper-samples` robots of the paper scenario's own 20 s, all threads, plant step
    1 ms: the issue's 10,000-sample Monte Carlo at full length.

Both (a) and (b) at plant step 1 ms (the issue's figures) and 0.25 ms (ndob's default).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

import numba
import numpy as np

from ndob import fast
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
from ndob.models import Scara
from ndob.observers import PaperObserver
from ndob.references import SquareWave
from ndob.simulation import RigidBodyPlant, SimulationSettings, simulate

AMPLITUDE = np.array([0.5, 0.5, 0.1, 0.5])
TARGET_SINGLE_MS = 20.0
TARGET_BATCH_S = 60.0


def paper_loop(plant_step: float, integrator: str = "rk4"):  # type: ignore[no-untyped-def]
    """(plant, controller, reference) of the paper's scenario."""
    disturbance = DisturbanceSum(
        (StribeckFriction(), EndEffectorWrench.payload((10.0, 5.0), (7.0,)))
    )
    plant = RigidBodyPlant(Scara(), disturbance, step=plant_step, integrator=integrator)  # type: ignore[arg-type]
    law = ComputedTorque.create(Scara(), 16.0, 6.0)
    controller = DisturbanceCompensated(law, PaperObserver(Scara(), 10.0, 10.0))
    return plant, controller, SquareWave.create(AMPLITUDE, 10.0)


def best_of(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def single_runs(duration: float, plant_step: float, python_seconds: float) -> dict[str, float]:
    """Wall seconds per simulated second of each path."""
    plant, ctrl, ref = paper_loop(plant_step)
    settings = SimulationSettings(duration=duration)
    out = {}
    for kernel in ("specialized", "generic"):
        fast.simulate_compiled(plant, ctrl, ref, settings, kernel=kernel)  # load or compile
        run = lambda: fast.simulate_compiled(plant, ctrl, ref, settings, kernel=kernel)  # noqa: B023, E731
        out[kernel] = best_of(run, 5) / duration
    py_settings = SimulationSettings(duration=min(duration, python_seconds))
    out["python"] = (
        best_of(lambda: simulate(plant, ctrl, ref, py_settings), 1) / py_settings.duration
    )
    ivp_plant, _, _ = paper_loop(plant_step, "solve_ivp")
    piece = SimulationSettings(duration=0.5)
    other_level = ref.evaluate(0.0).position - 2.0 * AMPLITUDE
    quiet = best_of(lambda: simulate(ivp_plant, ctrl, ref, piece), 1)
    edge = best_of(lambda: simulate(ivp_plant, ctrl, ref, piece, initial_position=other_level), 1)
    out["solve_ivp"] = (quiet + edge) / 2 / 0.5
    return out


def batch_items(count: int, duration: float, plant_step: float, seed: int = 0) -> list[tuple]:  # type: ignore[type-arg]
    rng = np.random.default_rng(seed)
    plant, ctrl, ref = paper_loop(plant_step)
    friction = StribeckFriction()
    settings = SimulationSettings(duration=duration)
    items = []
    for _ in range(count):
        scale = rng.uniform(0.5, 1.5)
        scaled = dataclasses.replace(
            friction,
            coulomb=tuple(scale * np.array(friction.coulomb)),
            static=tuple(scale * np.array(friction.static)),
            viscous=tuple(scale * np.array(friction.viscous)),
        )
        weights = (rng.uniform(5.0, 15.0), rng.uniform(2.5, 7.5))
        payload = EndEffectorWrench.payload(weights, (7.0,))
        sample = dataclasses.replace(plant, disturbance=DisturbanceSum((scaled, payload)))
        items.append((sample, ctrl, ref, settings))
    return items


def batch_rows(
    counts: list[int], duration: float, plant_step: float, generic_max: int
) -> list[dict[str, float]]:
    all_threads = numba.config.NUMBA_NUM_THREADS
    for kernel in ("specialized", "generic"):  # warm both kernels
        fast.run_batch_arrays(batch_items(2, min(duration, 0.1), plant_step), kernel=kernel)
    rows = []
    for count in counts:
        t0 = time.perf_counter()
        stacked = fast.stack(batch_items(count, duration, plant_step))
        setup = time.perf_counter() - t0
        kernels = ("specialized", "generic") if count <= generic_max else ("specialized",)
        for kernel in kernels:
            for threads in sorted({1, all_threads}):
                repeat = 3 if count * duration <= 100 else 1
                run = lambda: fast.run_batch_arrays(stacked, threads=threads, kernel=kernel)  # noqa: B023, E731
                wall = best_of(run, repeat)
                rows.append({
                    "N": count,
                    "threads": threads,
                    "kernel": kernel,
                    "wall": wall,
                    "setup": setup,
                    "per_robot_second": wall / (count * duration),
                })  # fmt: skip
    return rows


def print_single(results: dict[float, dict[str, float]], duration: float, python_s: dict) -> None:  # type: ignore[type-arg]
    print(f"\n(a) one paper-scenario simulation of {duration:g} s, control 1 ms, warm")
    head = (
        f"{'plant step':>10} | {'path':<44} | {'ms per sim s':>12} | {'ms per run':>10} | "
        f"{'× specialized':>13}"
    )
    print(head)
    print("-" * len(head))
    for step, res in results.items():
        timed = min(duration, python_s[step])
        python_note = "" if timed >= duration else f" (timed on {timed:g} s)"
        labels = {
            "specialized": "compiled, specialised kernel (best of 5)",
            "generic": "compiled, generic kernel (best of 5)",
            "python": "Python loop, RK4 plant" + python_note,
            "solve_ivp": "Python loop, solve_ivp plant (2 × 0.5 s)",
        }
        for key, label in labels.items():
            per = res[key] * 1e3
            ratio = res[key] / res["specialized"]
            row = f"{step * 1e3:>8g}ms | {label:<44} | {per:>12.3f} | {per * duration:>10.1f}"
            print(f"{row} | {ratio:>13.1f}")
    single = results[1e-3]["specialized"] * duration * 1e3
    verdict = ("meets it" if single < TARGET_SINGLE_MS else "misses it") if duration >= 10 else ""
    print(
        f"target: one 10 s simulation < {TARGET_SINGLE_MS:g} ms warm at plant step 1 ms: "
        f"{duration:g} s took {single:.1f} ms {verdict}"
    )


def _baseline(rows: list[dict], row: dict) -> float | None:  # type: ignore[type-arg]
    """The generic kernel's cost per robot·s at the same N and threads, or the largest N."""
    generic = [r for r in rows if r["kernel"] == "generic" and r["threads"] == row["threads"]]
    same = [r for r in generic if r["N"] == row["N"]]
    pick = same or sorted(generic, key=lambda r: r["N"])[-1:]
    return pick[0]["per_robot_second"] if pick else None


def print_batch(rows_by_step: dict, python: dict[float, float], duration: float) -> None:  # type: ignore[type-arg]
    print(
        f"\n(b) Monte Carlo via run_batch_arrays, {duration:g} s per robot, control 1 ms "
        f"(numba threading layer: {numba.threading_layer()})"
    )
    head = (
        f"{'plant step':>10} | {'N':>6} | {'threads':>7} | {'kernel':<11} | {'wall s':>8} | "
        f"{'µs per robot·sim s':>18} | {'× generic':>9} | {'× Python':>8} | {'setup s':>7}"
    )
    print(head)
    print("-" * len(head))
    for step, rows in rows_by_step.items():
        for r in rows:
            per = r["per_robot_second"]
            base = _baseline(rows, r)
            vs_generic = f"{base / per:>9.2f}" if base else f"{'':>9}"
            row = (
                f"{step * 1e3:>8g}ms | {r['N']:>6} | {r['threads']:>7} | {r['kernel']:<11} | "
                f"{r['wall']:>8.3f} | {per * 1e6:>18.1f} | {vs_generic} | "
                f"{python[step] / per:>8.0f} | {r['setup']:>7.2f}"
            )
            print(row)
    for r in rows_by_step.get(1e-3, []):
        if r["N"] == 10000 and r["threads"] >= 2 and r["kernel"] == "specialized":
            total = r["wall"] + r["setup"]
            ok = total < TARGET_BATCH_S
            print(
                f"target: 10,000-sample Monte Carlo ({duration:g} s each) < {TARGET_BATCH_S:g} s "
                f"on 2 cores: {r['wall']:.1f} s kernel + {r['setup']:.1f} s setup = {total:.1f} s, "
                f"{'meets' if ok else 'misses'} it"
            )


def paper_monte_carlo(count: int) -> None:
    """(c): `count` robots of the paper's full 20 s at plant step 1 ms, all threads."""
    t0 = time.perf_counter()
    stacked = fast.stack(batch_items(count, 20.0, 1e-3))
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    fast.run_batch_arrays(stacked)
    wall = time.perf_counter() - t0
    total = wall + setup
    print(
        f"\n(c) {count} robots × the paper's 20 s, plant step 1 ms, "
        f"{numba.config.NUMBA_NUM_THREADS} threads, specialised kernel: {wall:.1f} s kernel "
        f"({wall / (count * 20.0) * 1e6:.0f} µs per robot·s) + {setup:.1f} s setup = "
        f"{total:.1f} s; target < {TARGET_BATCH_S:g} s: {'meets' if total < TARGET_BATCH_S else 'misses'} it"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    parser.add_argument(
        "--samples", default="1,100,1000,10000", help="batch sizes at plant step 1 ms"
    )
    parser.add_argument(
        "--fine-samples", default="1,100,1000", help="batch sizes at plant step 0.25 ms"
    )
    parser.add_argument(
        "--generic-max", type=int, default=1000, help="largest N also run in the generic kernel"
    )
    parser.add_argument(
        "--paper-samples", type=int, default=10000, help="(c): robots of 20 s (0 to skip)"
    )
    parser.add_argument(
        "--quick", action="store_true", help="1 s runs and small batches (a smoke test)"
    )
    args = parser.parse_args()
    if args.quick:
        args.duration, args.samples, args.fine_samples = 1.0, "1,10,100", "1,10"
        args.paper_samples = 10
    python_seconds = {1e-3: 10.0, 2.5e-4: 2.0}
    singles = {
        step: single_runs(args.duration, step, python_seconds[step]) for step in (1e-3, 2.5e-4)
    }
    print_single(singles, args.duration, python_seconds)
    sizes = {1e-3: args.samples, 2.5e-4: args.fine_samples}
    rows = {
        step: batch_rows(
            [int(x) for x in sizes[step].split(",") if x], args.duration, step, args.generic_max
        )
        for step in sizes
    }
    print_batch(rows, {step: res["python"] for step, res in singles.items()}, args.duration)
    if args.paper_samples > 0:
        paper_monte_carlo(args.paper_samples)


if __name__ == "__main__":
    main()
