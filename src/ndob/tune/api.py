"""`ndob.tune.tune`: per observer family, the bandwidth that meets a requirement, with the
predicted delay, noise and stability margin, a scenario that runs the recommendation, and
Theorem 1's check of the gains (docs/tuning.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ndob.controllers import ComputedTorque, check_theorem1
from ndob.controllers.theorem1 import Theorem1Report
from ndob.errors import ConfigError
from ndob.tune.families import FAMILIES, Family, family
from ndob.tune.predict import Setup
from ndob.tune.search import Recommendation, Requirement, recommend


@dataclass(frozen=True, eq=False)
class TuningResult:
    """The recommendations of every family (in `FAMILIES` order), the Theorem 1 report for
    the law's gains with the paper observer's recommended α (None when that family has no
    recommendation), and the robot's `[plant]` / `[controller]` tables for the scenario."""

    setup: Setup
    requirement: Requirement
    recommendations: tuple[Recommendation, ...]
    theorem1: Theorem1Report | None
    kp: Any
    kv: Any
    robot: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain data: the requirement, the setup's numbers and one row per family."""
        rows = []
        for rec in self.recommendations:
            row: dict[str, Any] = {"family": rec.family.kind, "found": rec.found}
            if rec.found and rec.prediction is not None and rec.bandwidth is not None:
                p = rec.prediction
                row.update(
                    bandwidth=rec.bandwidth,
                    gains=rec.family.gains(self.setup, rec.bandwidth),
                    delay=p.delay,
                    delays=p.delays.tolist(),
                    noise=p.noise.tolist(),
                    detection_delay=_finite(p.detection_delay),
                    margin=p.margin,
                    observer_margin=p.observer_margin,
                )
            else:
                row["reason"] = rec.reason
            rows.append(row)
        return {
            "requirement": {
                "kind": self.requirement.kind,
                "value": self.requirement.value,
                "step": self.requirement.steps(self.setup.n_joints).tolist(),
                "threshold_sigmas": self.requirement.threshold_sigmas,
            },
            "control_period": self.setup.control_period,
            "q0": self.setup.q0.tolist(),
            "position_std": self.setup.position_std.tolist(),
            "velocity_std": self.setup.velocity_std.tolist(),
            "families": rows,
            "theorem1": None if self.theorem1 is None else self.theorem1.to_dict(),
        }

    def table(self) -> str:
        from ndob.tune.report import table

        return table(self)

    def scenario_toml(self, duration: float = 5.0) -> str:
        from ndob.tune.report import scenario_toml

        return scenario_toml(self, duration)


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def tune(
    setup: Setup,
    requirement: Requirement,
    families: tuple[str, ...] | None = None,
    robot: dict[str, Any] | None = None,
) -> TuningResult:
    """Recommend a bandwidth per family (`families`: scenario kinds, default all of
    `ndob.tune.families.FAMILIES`) for `requirement` in `setup`, whose law must be
    `ComputedTorque` (its gains go into Theorem 1's check and the scenario). `robot`: the
    `[plant]`/`[controller]` keys naming the model (default `model = <model.name>`)."""
    law = setup.law
    if not isinstance(law, ComputedTorque):
        raise ConfigError(
            f"ndob tune tunes for computed torque; the setup's law is {type(law).__name__}"
        )
    chosen: tuple[Family, ...] = (
        FAMILIES if families is None else tuple(family(k) for k in families)
    )
    if not chosen:
        raise ConfigError("give at least one observer family to tune")
    recs = tuple(recommend(f, setup, requirement) for f in chosen)
    kp, kv = _gain(law.kp), _gain(law.kv)
    theorem = None
    for rec in recs:
        if rec.family.kind == "paper" and rec.bandwidth is not None:
            alpha = float(rec.family.keys(setup, rec.bandwidth)["alpha"])
            theorem = check_theorem1(kp, kv, alpha, setup.gamma, setup.n_joints, warn=False)
    if robot is None:
        name = getattr(setup.model, "name", None)
        if not isinstance(name, str) or not name:
            raise ConfigError(
                "the model has no bundled name; give robot = the [plant]/[controller] keys "
                "(e.g. {'urdf': 'arm.urdf'}) for the scenario"
            )
        robot = {"model": name}
    return TuningResult(setup, requirement, recs, theorem, kp, kv, dict(robot))


def _gain(matrix: Any) -> Any:
    """k for k I, the diagonal for a diagonal matrix (how the scenario and Theorem 1 take it)."""
    m = np.asarray(matrix, dtype=float)
    diag = np.diag(m)
    if not np.allclose(m, np.diag(diag)):
        raise ConfigError("ndob tune needs diagonal K_p and K_v (the scenario keys are diagonals)")
    return float(diag[0]) if np.all(diag == diag[0]) else diag.tolist()


def setup_for_model(
    model: Any,
    control_period: float,
    kp: Any,
    kv: Any,
    q0: Any,
    position_std: Any,
    velocity_std: Any,
    gamma: float = 10.0,
) -> Setup:
    """A `Setup` with computed torque of gains `kp`, `kv` (numbers or diagonals) on `model`
    (a model object or a bundled name, `ndob models`)."""
    if isinstance(model, str):
        from ndob.models import load

        model = load(model)
    law = ComputedTorque.create(model, kp, kv)
    return Setup(model, q0, control_period, law, position_std, velocity_std, gamma)


def setup_from_scenario(path: str | Path, case: str | None = None) -> tuple[Setup, dict[str, Any]]:
    """The `Setup` of a scenario file's case (default its first): the controller's model and
    law, the control period, the noise of `[noise]`, q₀ the reference at t = 0; and the
    `[controller]` keys that name its robot."""
    from ndob.engine.spec import initial_state
    from ndob.scenario import build_case, load_scenario

    scenario = load_scenario(path)
    names = list(scenario.to_dict()["cases"])
    if not names:
        raise ConfigError(f"{path}: the scenario has no [cases] to take the controller from")
    built = build_case(scenario, case if case is not None else names[0])
    law = built.controller.law
    model = law.model
    q0, _ = initial_state(built.reference, model.n_joints, None, None)
    noise = built.settings.noise
    setup = Setup(
        model, q0, built.settings.control_period, law, noise.position_std, noise.velocity_std
    )
    table = scenario.to_dict()["controller"]
    robot = {k: v for k, v in table.items() if k not in ("law", "kp", "kv")}
    return setup, robot
