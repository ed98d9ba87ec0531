"""Gain tuning (`ndob tune`): per observer family, the bandwidth that meets a requirement on
the estimation delay, the τ̂ noise or the collision-detection delay, predicted from the
sampled closed loop (`ndob.observers.sampled_loop`) and checked for stability
(docs/tuning.md).

    from ndob.tune import Requirement, setup_for_model, tune

    setup = setup_for_model("scara", 1e-3, kp=100.0, kv=20.0, q0=[0.0] * 4,
                            position_std=1e-5, velocity_std=2e-3)
    result = tune(setup, Requirement("delay", 0.05))
    print(result.table())
    print(result.scenario_toml())
"""

from ndob.tune.api import TuningResult, setup_for_model, setup_from_scenario, tune
from ndob.tune.families import FAMILIES, Family
from ndob.tune.predict import FRACTION, Prediction, Setup, crossing_time, predict
from ndob.tune.search import Recommendation, Requirement, recommend

__all__ = [
    "FAMILIES",
    "FRACTION",
    "Family",
    "Prediction",
    "Recommendation",
    "Requirement",
    "Setup",
    "TuningResult",
    "crossing_time",
    "predict",
    "recommend",
    "setup_for_model",
    "setup_from_scenario",
    "tune",
]
