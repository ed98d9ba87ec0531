"""The sampled-data simulator and its continuous-time reference mode."""

from ndob.simulation.integrators import rk4_interval, rk4_step
from ndob.simulation.loop import simulate
from ndob.simulation.plant import Plant, RigidBodyPlant
from ndob.simulation.settings import SensorNoise, SimulationSettings

__all__ = [
    "Plant",
    "RigidBodyPlant",
    "SensorNoise",
    "SimulationSettings",
    "rk4_interval",
    "rk4_step",
    "simulate",
]

from ndob.simulation.continuous import simulate_continuous

__all__ += ["simulate_continuous"]
