"""The first-order observers (the paper's, eq. (2), generalized momentum) on the Panda, at
a matched bandwidth, under a constant disturbance: the estimate converges to it within the
bound their docstrings state (the error decays at least as e^{−ω t} in every mode, so after
1 s at ω = 20 rad/s it is below 1e-3 of the step, plus the sampled-data residue)."""

from __future__ import annotations

import numpy as np
import pytest

from ndob import simulate
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import StepTorque
from ndob.models import load
from ndob.observers import AccelerationObserver, MomentumObserver, PaperObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SimulationSettings

POSE = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
STEP = np.array([1.0, 2.0, 1.0, 1.5, 0.3, 0.3, 0.1])


@pytest.mark.parametrize("cls", [PaperObserver, AccelerationObserver, MomentumObserver])
def test_first_order_observers_converge_on_the_panda(cls) -> None:  # type: ignore[no-untyped-def]
    panda = load("panda")
    observer = cls.from_bandwidth(panda, 20.0)
    plant = RigidBodyPlant(panda, StepTorque(0.2, (0.0,) * 7, tuple(STEP)), step=5e-4)
    law = ComputedTorque.create(panda, 100.0, 20.0)
    ref = Sinusoid.create(np.full(7, 0.05), np.full(7, 0.5), offset=POSE)
    settings = SimulationSettings(duration=1.5, control_period=1e-3)
    result = simulate(plant, DisturbanceCompensated(law, observer), ref, settings)
    assert result.metadata["path"] == "compiled"
    late = result.t >= 1.2
    error = np.abs(result.tau_hat[late] - result.tau_d[late]).max(axis=0)
    assert np.all(error < 2e-3 * np.abs(STEP).max()), error
