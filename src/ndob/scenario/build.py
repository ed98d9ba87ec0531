"""Turn a validated scenario dict into the objects of one case, and run cases.

The plant and the controller always get *separate* model objects, built from their own
sections, so that model mismatch is a one-line change in the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ndob.controllers import ComputedTorque, DisturbanceCompensated, PDGravity
from ndob.disturbances import (
    ConstantTorque,
    Disturbance,
    EndEffectorWrench,
    SinusoidalTorque,
    StepTorque,
    StribeckFriction,
)
from ndob.disturbances.base import total
from ndob.errors import ConfigError
from ndob.models.base import Manipulator
from ndob.observers import (
    AccelerationObserver,
    MomentumObserver,
    NoObserver,
    Observer,
    PaperObserver,
)
from ndob.references import Quintic, Reference, Sinusoid, SquareWave, Step
from ndob.results import SimulationResult
from ndob.simulation.dispatch import run_closed_loop
from ndob.simulation.plant import Plant, RigidBodyPlant
from ndob.simulation.settings import SensorNoise, SimulationSettings


@dataclass(frozen=True)
class Case:
    """Everything needed to run one case of a scenario."""

    name: str
    plant: Plant
    controller: DisturbanceCompensated
    reference: Reference
    settings: SimulationSettings
    mode: str
    path: str


def _resolve(base_dir: str, value: str) -> str:
    p = Path(value)
    return str(p if p.is_absolute() else Path(base_dir) / p)


def build_model(section: dict[str, Any], base_dir: str, where: str) -> Manipulator:
    """The robot model of a [plant] or [controller] section, mismatch applied."""
    from ndob import models

    model: Manipulator

    if section["urdf"]:
        model = models.from_urdf(
            _resolve(base_dir, section["urdf"]), tool_frame=section["tool_frame"] or None
        )
    elif section["mjcf"]:
        model = models.from_mjcf(
            _resolve(base_dir, section["mjcf"]), tool_frame=section["tool_frame"] or None
        )
    else:
        model = models.load(section["model"])
    mass, inertia = section["mass_scale"], section["inertia_scale"]
    if np.any(np.asarray(mass, dtype=float) != 1.0) or np.any(
        np.asarray(inertia, dtype=float) != 1.0
    ):
        model = models.scaled(model, mass, inertia)
    if section["payload_mass"]:
        model = models.with_payload(model, float(section["payload_mass"]))
    return model


def build_reference(spec: dict[str, Any]) -> Reference:
    kind = spec["kind"]
    if kind == "square":
        return SquareWave.create(
            spec["amplitude"],
            _broadcast(spec["period"], spec["amplitude"]),
            _broadcast(spec["offset"], spec["amplitude"]),
        )
    if kind == "step":
        return Step.create(
            _broadcast(spec["initial"], spec["final"]),
            spec["final"],
            _broadcast(spec["time"], spec["final"]),
        )
    if kind == "sinusoid":
        a = spec["amplitude"]
        return Sinusoid.create(
            a,
            _broadcast(spec["frequency"], a),
            _broadcast(spec["phase"], a),
            _broadcast(spec["offset"], a),
        )
    return Quintic.create(
        _broadcast(spec["start"], spec["goal"]), spec["goal"], spec["t_start"], spec["duration"]
    )


def _broadcast(value: Any, like: Any) -> Any:
    n = np.size(like)
    return (
        np.broadcast_to(np.asarray(value, dtype=float), (n,)).tolist()
        if np.ndim(value) == 0
        else value
    )


def build_disturbance(terms: list[dict[str, Any]], model: Manipulator) -> Disturbance:
    built: list[Disturbance] = []
    n = model.n_joints
    for i, spec in enumerate(terms):
        kind = spec["kind"]
        where = f"[[disturbance]] #{i + 1} ({kind})"
        if kind == "stribeck":
            eps = spec["smooth_epsilon"] or None
            vec = {
                k: _broadcast(spec[k], np.zeros(n))
                for k in ("coulomb", "static", "viscous", "stribeck_velocity")
            }
            term: Disturbance = StribeckFriction(smooth_epsilon=eps, **vec)
            if term.n_joints != n:  # type: ignore[attr-defined]
                raise ConfigError(f"{where}: has {term.n_joints} joints, the plant has {n}")  # type: ignore[attr-defined]
        elif kind == "payload":
            term = EndEffectorWrench.payload(tuple(spec["weights"]), tuple(spec["switch_times"]))
        elif kind == "wrench":
            term = EndEffectorWrench(
                tuple(spec["times"]), tuple(tuple(w) for w in spec["wrenches"])
            )
        elif kind == "constant":
            term = ConstantTorque(tuple(_broadcast(spec["value"], np.zeros(n))))
        elif kind == "step":
            term = StepTorque(
                float(spec["time"]),
                tuple(_broadcast(spec["before"], np.zeros(n))),
                tuple(_broadcast(spec["after"], np.zeros(n))),
            )
        elif kind == "sinusoid":
            z = np.zeros(n)
            term = SinusoidalTorque(
                *(
                    tuple(_broadcast(spec[k], z))
                    for k in ("amplitude", "frequency", "phase", "offset")
                )
            )
        else:  # declared_friction: what the URDF/MJCF declares
            declared = getattr(model, "declared_friction", None)
            if declared is None:
                raise ConfigError(f"{where}: the plant model declares no joint friction")
            term = declared.as_stribeck()
        built.append(term)
    return total(built)


def build_observer(case: dict[str, Any], model: Manipulator, sample_time: float) -> Observer:
    kind = case["observer"]
    if kind == "none":
        return NoObserver(model.n_joints)
    if kind == "paper":
        return PaperObserver(
            model,
            float(case["alpha"]),
            float(case["gamma"]),
            case["coupling_sign"],
            case["discretization"],
            sample_time=sample_time,
        )
    if kind == "acceleration":
        return AccelerationObserver.create(model, case["gain"])
    return MomentumObserver.create(model, case["gain"])


def build_case(scenario: dict[str, Any], name: str) -> Case:
    """The plant, controller, reference and settings of case `name`."""
    if name not in scenario["cases"]:
        raise ConfigError(
            f"{scenario['source']}: no case {name!r}; cases are {', '.join(scenario['cases'])}"
        )
    case = scenario["cases"][name]
    base = scenario.get("base_dir", ".")
    sim, noise = scenario["simulation"], scenario["noise"]
    plant_model = build_model(scenario["plant"], base, "[plant]")
    ctrl_model = build_model(scenario["controller"], base, "[controller]")
    if plant_model.n_joints != ctrl_model.n_joints:
        raise ConfigError(
            f"{scenario['source']}: the plant model has {plant_model.n_joints} joints but the "
            f"controller model has {ctrl_model.n_joints}"
        )
    reference = build_reference(scenario["reference"])
    if reference.n_joints != plant_model.n_joints:
        raise ConfigError(
            f"{scenario['source']} [reference]: has {reference.n_joints} joints but the model "
            f"{plant_model.name!r} has {plant_model.n_joints}"
        )
    disturbance = build_disturbance(scenario["disturbance"], plant_model)
    plant = build_plant(scenario["plant"], plant_model, disturbance, sim, base)
    ctrl = scenario["controller"]
    kp = case["kp"] if case["kp"] != [] else ctrl["kp"]
    kv = case["kv"] if case["kv"] != [] else ctrl["kv"]
    try:
        law_cls = ComputedTorque if ctrl["law"] == "computed_torque" else PDGravity
        law = law_cls.create(ctrl_model, kp, kv)
    except ValueError as exc:
        raise ConfigError(f"{scenario['source']} [controller]: {exc}") from exc
    controller = DisturbanceCompensated(
        law, build_observer(case, ctrl_model, sim["control_period"])
    )
    limit = sim["torque_limit"]
    settings = SimulationSettings(
        duration=sim["duration"],
        control_period=sim["control_period"],
        noise=SensorNoise(noise["position_std"], noise["velocity_std"], int(noise["seed"])),
        torque_limit=None
        if limit == []
        else (tuple(limit) if isinstance(limit, list) else float(limit)),
        state_bound=sim["state_bound"],
    )
    return Case(name, plant, controller, reference, settings, sim["mode"], sim["path"])


def build_plant(
    section: dict[str, Any],
    model: Manipulator,
    disturbance: Disturbance,
    sim: dict[str, Any],
    base: str,
) -> Plant:
    if section["backend"] == "mujoco":
        from ndob.simulation.mujoco_plant import MujocoPlant

        if not section["mjcf"]:
            raise ConfigError("[plant] backend = 'mujoco' needs an mjcf file")
        return MujocoPlant.from_mjcf(
            _resolve(base, section["mjcf"]),
            disturbance=disturbance,
            tool_site_or_body=section["tool_frame"] or None,
            timestep=section["timestep"] or sim["plant_step"],
            friction=section["friction"],
        )
    return RigidBodyPlant(model, disturbance, step=sim["plant_step"], integrator=sim["integrator"])


def run_case(scenario: dict[str, Any], name: str) -> SimulationResult:
    """Build and run one case; a diverged run returns its partial result flagged `diverged`."""
    from ndob.errors import SimulationDiverged

    case = build_case(scenario, name)
    meta = {"scenario": scenario["scenario"]["name"], "case": name, "source": scenario["source"]}
    try:
        return run_closed_loop(
            case.plant,
            case.controller,
            case.reference,
            case.settings,
            case.mode,  # type: ignore[arg-type]
            case.path,  # type: ignore[arg-type]
            meta,
        )
    except SimulationDiverged as exc:
        partial: SimulationResult = exc.partial
        return partial
