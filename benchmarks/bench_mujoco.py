"""Cost per simulated second of the paper's SCARA closed loop: MuJoCo plant vs RigidBodyPlant.

Both plants run inside the same Python sampled-data loop (`ndob.simulation.simulate`) with
the paper's controller (computed torque K_p = 16 I, K_v = 6 I, observer α = γ = 10), the
Stribeck friction defaults of NOTES.md §5, and the payload 10 N → 5 N (NOTES.md §6; the
switch is placed at 35 % of the run, where 7 s sits in the paper's 20 s). The controller
uses the closed-form SCARA; the MuJoCo plant's model is Pinocchio's reading of the bundled
MJCF twin, so the loop takes its model-mismatch path (one extra `mj_forward` per sample).

    PYTHONPATH=src python benchmarks/bench_mujoco.py --duration 2 --repeat 3
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

import ndob.models
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
from ndob.models.scara import Scara
from ndob.observers.nonlinear import PaperObserver
from ndob.references import SquareWave
from ndob.results import SimulationResult
from ndob.simulation import RigidBodyPlant, SimulationSettings, simulate
from ndob.simulation.mujoco_plant import FrictionMode, IntegratorName, MujocoPlant

SCARA_XML = Path(ndob.models.__file__).parent / "data" / "scara.xml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds (2)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per plant; best kept (3)")
    parser.add_argument("--step", type=float, default=2.5e-4, help="plant step, s (2.5e-4)")
    args = parser.parse_args()

    scara = Scara()
    controller = DisturbanceCompensated(
        ComputedTorque.create(scara, 16.0, 6.0), PaperObserver(scara, 10.0, 10.0)
    )
    reference = SquareWave.create([0.5, 0.5, 0.1, 0.5], [args.duration] * 4)
    settings = SimulationSettings(duration=args.duration, control_period=1e-3)
    friction = StribeckFriction()
    payload = EndEffectorWrench.payload((10.0, 5.0), (round(0.35 * args.duration, 3),))
    disturbance = DisturbanceSum((friction, payload))

    def mujoco_plant(mode: FrictionMode, integrator: IntegratorName) -> Callable[[], MujocoPlant]:
        return lambda: MujocoPlant.from_mjcf(
            SCARA_XML, "tool", disturbance, timestep=args.step, integrator=integrator, friction=mode
        )

    plants: dict[str, Callable[[], object]] = {
        "RigidBodyPlant rk4 (eq. 18 per stage)": lambda: RigidBodyPlant(
            scara, disturbance, step=args.step
        ),
        "MujocoPlant rk4, friction=ndob": mujoco_plant("ndob", "rk4"),
        "MujocoPlant rk4, friction=mujoco": mujoco_plant("mujoco", "rk4"),
        "MujocoPlant euler, friction=mujoco": mujoco_plant("mujoco", "euler"),
    }
    results: dict[str, tuple[float, SimulationResult]] = {}
    for label, build in plants.items():
        best = np.inf
        for _ in range(args.repeat):
            plant = build()
            start = time.perf_counter()
            result = simulate(plant, controller, reference, settings)  # type: ignore[arg-type]
            best = min(best, time.perf_counter() - start)
        results[label] = (best, result)

    base_time, base = next(iter(results.values()))
    print(f"MuJoCo {mujoco.__version__}, plant step {args.step:g} s, control 1 kHz, "
          f"{args.duration:g} s simulated, best of {args.repeat}")  # fmt: skip
    header = (
        f"{'plant':38s} {'wall s':>8s} {'s / sim s':>10s} {'× rigid':>8s} {'max|Δq| vs rigid':>17s}"
    )
    print(header)
    print("-" * len(header))
    for label, (wall, result) in results.items():
        deviation = float(np.abs(result.q - base.q).max())
        print(
            f"{label:38s} {wall:8.3f} {wall / args.duration:10.3f} "
            f"{wall / base_time:8.2f} {deviation:17.2e}"
        )


if __name__ == "__main__":
    main()
