"""The labelled result of a run from its record: what the sampled loop and the continuous
mode both return (`ndob.results.SimulationResult`), with the run's metadata."""

from __future__ import annotations

from typing import Any

import numpy as np

from ndob.analysis.lyapunov import lyapunov
from ndob.results import SERIES, SimulationResult
from ndob.simulation.settings import SimulationSettings


def _stage_record(stage: Any) -> dict[str, Any]:
    """A sensing or actuation stage as metadata: its class and its fields."""
    import dataclasses

    record: dict[str, Any] = {"stage": type(stage).__name__}
    if dataclasses.is_dataclass(stage):
        names = [f.name for f in dataclasses.fields(stage)]
        used = getattr(stage, "used_fields", None)  # a stage may say which fields it reads
        for name in used() if used is not None else names:
            value = getattr(stage, name)
            record[name] = list(value) if isinstance(value, tuple) else value
    return record


def assemble(
    record: np.ndarray,
    t: np.ndarray,
    count: int,
    plant: Any,
    controller: Any,
    settings: SimulationSettings,
    metadata: dict[str, Any],
    failure: str | None,
) -> SimulationResult:
    """The labelled result of a run from its record (7, ≥ count, n) (see `ndob.results`)."""
    from ndob.controllers.laws import ComputedTorque
    from ndob.observers import PaperObserver

    # Views of the run's own record (allocated for this run): no copies.
    a = {name: record[r, :count] for r, name in enumerate(SERIES)}
    v_series = np.full(count, np.nan)
    law, observer = controller.law, controller.observer
    if isinstance(observer, PaperObserver) and isinstance(law, ComputedTorque):
        v_series = lyapunov(
            a["q_d"] - a["q"], a["dq_d"] - a["dq"], a["tau_d"] - a["tau_hat"],
            law.kp, law.kv, observer.gamma,
        )  # fmt: skip
    model = plant.model
    meta: dict[str, Any] = {
        "plant": plant.describe(),
        "controller_model": controller.model.name,
        "law": type(law).__name__,
        "observer": type(observer).__name__,
        "control_period": settings.control_period,
        "duration": settings.duration,
        "noise": {
            "position_std": settings.noise.position_std,
            "velocity_std": settings.noise.velocity_std,
            "seed": settings.noise.seed,
        },
        "torque_limit": settings.torque_limit,
        "sensing": [_stage_record(s) for s in settings.sensing],
        "actuation": [_stage_record(s) for s in settings.actuation],
        "observer_torque": settings.observer_torque,
        "mode": "sampled",
        **metadata,
    }
    return SimulationResult(
        t=np.array(t[:count]),
        lyapunov=v_series,
        joint_names=tuple(model.joint_names),
        joint_kinds=tuple(getattr(k, "value", k) for k in model.joint_kinds),
        metadata=meta,
        diverged=failure is not None,
        error=failure,
        **a,
    )
