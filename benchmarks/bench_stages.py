"""Cost of the sensing and actuation stages: a Monte Carlo with every stage on against the
same Monte Carlo with every stage off, in the same run.

    python benchmarks/bench_stages.py [--samples 32] [--duration 10] [--repeat 7]

For the SCARA (scenarios/paper_scara.toml, case `dob`) and the Panda
(scenarios/panda_payload.toml, case `dob`), `ndob.simulate_batch` over `--samples` loops
that differ in their random seeds, all cores, objects built and packed before timing,
each structure compiled (or loaded) before timing; wall-clock seconds per simulated
robot-second (samples × duration), best of `--repeat`, the two batches timed alternately.

"every stage on": an encoder (2¹⁸ counts, 1 µm), a Savitzky–Golay velocity estimate
(window 5, order 2), Gaussian noise, a 1-sample sensing delay, 1 % sensor packet loss, a
100 Hz command low-pass, a 1000 N·m/s rate limit, a torque limit, a 1-sample command delay
and 1 % command loss. "all off": none of them (the loop of every run before this change).

Rows: the paper's SCARA study (square wave: between its steps the joints of the noise-free
loop rest at exactly q̇ = 0, where the friction's exp and tanh return at once, so part of
the "on" cost there is the plant's friction evaluated at the small velocities that
quantisation and estimation leave, not the stages), the SCARA following a sinusoid (every
joint always moving: the stages' own cost), and the Panda of panda_payload.toml.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

from ndob.engine.spec import pack_loop
from ndob.scenario import KindSpec, build_case, bundled_scenario, load_scenario
from ndob.sensing import (
    CommandDelay,
    CommandLoss,
    CommandLowPass,
    EncoderQuantisation,
    SensorDelay,
    SensorLoss,
    TorqueRateLimit,
    VelocityEstimator,
)
from ndob.simulation import simulate_batch
from ndob.simulation.settings import SensorNoise

#: A reference every SCARA joint follows all the time (none rests at exactly q̇ = 0).
SINE = {"kind": "sinusoid", "amplitude": [0.5, 0.5, 0.05, 0.5], "frequency": 0.5}
ROBOTS = (
    ("SCARA, paper square wave", "paper_scara", None, 200.0),
    ("SCARA, sinusoid", "paper_scara", SINE, 200.0),
    ("Panda, sinusoid", "panda_payload", None, 300.0),
)


def loops(
    name: str, reference: Any, samples: int, duration: float, on: bool, limit: float
) -> list[Any]:
    sc = load_scenario(bundled_scenario(name))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))
    if reference is not None:
        table = {"phase": 0.0, "offset": 0.0, **reference}
        sc = dataclasses.replace(sc, reference=KindSpec.of(table, "kind"))
    case = build_case(sc, "dob")
    model = case.plant.model
    out = []
    for k in range(samples):
        settings = dataclasses.replace(case.settings, noise=SensorNoise(0.0, 0.0, k))
        if on:
            settings = dataclasses.replace(
                settings,
                noise=SensorNoise(1e-6, 1e-4, k),
                torque_limit=limit,
                sensing=(
                    EncoderQuantisation.from_counts(model, 2**18, 1e-6),
                    VelocityEstimator("savitzky_golay", window=5, order=2),
                    SensorDelay(1),
                    SensorLoss(0.01, 1000 + k),
                ),
                actuation=(
                    CommandLowPass(100.0),
                    TorqueRateLimit(1000.0),
                    CommandDelay(1),
                    CommandLoss(0.01, 2000 + k),
                ),
            )
        out.append(pack_loop(case.plant, case.controller, case.reference, settings))
    return out


def timed(items: list[Any]) -> float:
    start = time.perf_counter()
    batch = simulate_batch(items)
    elapsed = time.perf_counter() - start
    assert not any(batch.errors), batch.errors
    return elapsed


def best_of(repeat: int, off: list[Any], on: list[Any]) -> tuple[float, float]:
    """Best wall-clock time of each, the two batches timed alternately (so that a busy
    machine slows both alike)."""
    t_off, t_on = [], []
    for _ in range(repeat):
        t_off.append(timed(off))
        t_on.append(timed(on))
    return min(t_off), min(t_on)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s per run")
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    robot_seconds = args.samples * args.duration
    rows = []
    for label, name, reference, limit in ROBOTS:
        off = loops(name, reference, args.samples, args.duration, False, limit)
        on = loops(name, reference, args.samples, args.duration, True, limit)
        simulate_batch(off[:1])  # compile or load each structure before timing
        simulate_batch(on[:1])
        t_off, t_on = (t / robot_seconds for t in best_of(args.repeat, off, on))
        rows.append((label, t_off, t_on, t_on / t_off))
    print(
        f"Monte Carlo, {args.samples} samples × {args.duration:g} s, simulate_batch, "
        f"best of {args.repeat} (wall-clock ms per simulated robot-second)"
    )
    print("| robot | all stages off | every stage on | ratio (target ≤ 1.5×) |")
    print("|-------|---------------:|---------------:|------:|")
    for label, t_off, t_on, ratio in rows:
        print(f"| {label} | {1e3 * t_off:.3f} | {1e3 * t_on:.3f} | {ratio:.2f}× |")


if __name__ == "__main__":
    main()
