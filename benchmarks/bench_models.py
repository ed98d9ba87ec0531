"""Cost per simulated second of the closed loop for the 7-joint Panda through Pinocchio,
beside the closed-form SCARA measured in the same run (both on the Python path).

    python benchmarks/bench_models.py [--seconds 2] [--plant-step 1e-3]

Closed loop: computed torque + the paper's observer, Stribeck friction and an end-effector
payload, control period 1 ms. The table gives wall seconds per simulated second (best of
3, warm) and the ratio to the SCARA.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
from ndob.models import load
from ndob.observers import PaperObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SimulationSettings, simulate


def loop(name: str, plant_step: float):
    plant_model, ctrl_model = load(name), load(name)
    n = plant_model.n_joints
    friction = StribeckFriction((0.3,) * n, (0.5,) * n, (0.1,) * n, (0.05,) * n)
    payload = EndEffectorWrench.payload((0.0, 10.0), (0.5,))
    plant = RigidBodyPlant(plant_model, DisturbanceSum((friction, payload)), step=plant_step)
    law = ComputedTorque.create(ctrl_model, 100.0, 20.0)
    ctrl = DisturbanceCompensated(law, PaperObserver(ctrl_model, 5.0, 5.0))
    offset = np.zeros(n) if name == "scara" else np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
    ref = Sinusoid.create(np.full(n, 0.2), np.full(n, 0.3), 0.0, offset)
    return plant, ctrl, ref


def cost(name: str, seconds: float, plant_step: float) -> float:
    plant, ctrl, ref = loop(name, plant_step)
    simulate(plant, ctrl, ref, SimulationSettings(duration=0.05))  # warm up
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        simulate(plant, ctrl, ref, SimulationSettings(duration=seconds))
        best = min(best, time.perf_counter() - start)
    return best / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--plant-step", type=float, default=1e-3)
    args = parser.parse_args()
    baseline = cost("scara", args.seconds, args.plant_step)
    panda = cost("panda", args.seconds, args.plant_step)
    print(f"plant step {args.plant_step * 1e3:g} ms, control 1 ms, Python path, best of 3")
    print(f"{'model':<28}{'wall s / simulated s':>22}{'ratio to SCARA':>16}")
    print(f"{'SCARA (closed form)':<28}{baseline:>22.3f}{1.0:>16.2f}")
    print(f"{'Panda, 7R (Pinocchio)':<28}{panda:>22.3f}{panda / baseline:>16.2f}")
    print("target: Panda below 1 s of wall time per simulated second")


if __name__ == "__main__":
    main()
