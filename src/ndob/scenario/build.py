"""Turn a `Scenario` (`ndob.scenario.spec`) into the objects of one case, and run cases.

The plant and the controller always get *separate* model objects, built from their own
sections, so that model mismatch is a one-line change in the file.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ndob.contracts import Plant, Reference
from ndob.controllers import DisturbanceCompensated
from ndob.disturbances.base import total
from ndob.errors import ConfigError, NdobError, SimulationDiverged
from ndob.kinds import BuildContext
from ndob.models.base import Manipulator
from ndob.results import SimulationResult
from ndob.scenario.spec import KindSpec, RobotSpec, Scenario, SimulationSpec, Stages
from ndob.simulation.plant import RigidBodyPlant
from ndob.simulation.run import simulate
from ndob.simulation.settings import SensorNoise, SimulationSettings, check_run_size


@dataclass(frozen=True)
class Case:
    """Everything needed to run one case of a scenario (`scenario` and `source` name the
    scenario and its file in the run's metadata)."""

    name: str
    plant: Plant
    controller: DisturbanceCompensated
    reference: Reference
    settings: SimulationSettings
    mode: str
    path: str
    scenario: str = ""
    source: str = "<scenario>"


@contextlib.contextmanager
def _context(where: str) -> Iterator[None]:
    """Re-raise any ndob error of the block as a `ConfigError` prefixed with `where`."""
    try:
        yield
    except SimulationDiverged:
        raise
    except NdobError as exc:
        text = str(exc)  # a builder that names `where` itself is not prefixed twice
        raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from exc


def _resolve(base_dir: str, value: str) -> str:
    p = Path(value)
    return str(p if p.is_absolute() else Path(base_dir) / p)


def build_model(robot: RobotSpec, base_dir: str, where: str) -> Manipulator:
    """The robot model of a [plant] or [controller] section, mismatch applied."""
    from ndob import models

    model: Manipulator
    with _context(where):
        if robot.urdf:
            model = models.from_urdf(
                _resolve(base_dir, robot.urdf), tool_frame=robot.tool_frame or None
            )
        elif robot.mjcf:
            model = models.from_mjcf(
                _resolve(base_dir, robot.mjcf), tool_frame=robot.tool_frame or None
            )
        else:
            model = models.load(robot.model)
    mass, inertia = robot.mass_scale, robot.inertia_scale
    n = model.n_joints
    _length(where, "mass_scale", mass, n)
    _length(where, "inertia_scale", inertia, n)
    if np.any(np.asarray(mass, dtype=float) != 1.0) or np.any(
        np.asarray(inertia, dtype=float) != 1.0
    ):
        with _context(f"{where} mass_scale / inertia_scale"):
            model = models.scaled(model, mass, inertia)
    if robot.payload_mass:
        with _context(f"{where} payload_mass"):
            model = models.with_payload(model, float(robot.payload_mass))
    return model


def _length(where: str, key: str, value: Any, n: int) -> None:
    """A per-joint list must have n entries (a scalar broadcasts)."""
    if (
        isinstance(value, list)
        and len(value) not in (n,)
        and not (key == "torque_limit" and not value)
    ):
        raise ConfigError(
            f"{where}: '{key}' has {len(value)} entries but the robot has {n} joints; give "
            f"{n} numbers or one number for all"
        )


def build_kind(registry: Any, role: str, spec: dict[str, Any], key: str, ctx: BuildContext) -> Any:
    """The component of kind `spec[key]` of `role`, built by its kind (which checks its keys);
    errors are `ConfigError`s that start with `ctx.where`."""
    kind = registry.get_kind(role, spec[key], ctx.where)
    with _context(ctx.where):
        return kind.build(spec, ctx)


def build_reference(
    spec: KindSpec, n: int, where: str = "[reference]", registry: Any = None
) -> Reference:
    """The reference of a [reference] section for an n-joint robot (scalars broadcast)."""
    from ndob.registry import default

    ctx = BuildContext(n=n, model=None, control_period=0.0, where=where)
    table = spec.table("kind")
    return build_kind(registry or default(), "reference", table, "kind", ctx)  # type: ignore[no-any-return]


def build_disturbance(
    terms: Sequence[KindSpec],
    model: Manipulator,
    source: str = "<scenario>",
    registry: Any = None,
) -> Any:
    """The plant's disturbance: the sum of the [[disturbance]] terms, in order."""
    from ndob.registry import default

    built = []
    for i, term in enumerate(terms):
        where = f"{source} [[disturbance]] #{i + 1} ({term.kind})"
        ctx = BuildContext(n=model.n_joints, model=model, control_period=0.0, where=where)
        table = term.table("kind")
        built.append(build_kind(registry or default(), "disturbance", table, "kind", ctx))
    return total(built)


def build_case(scenario: Scenario, name: str) -> Case:
    """The plant, controller, reference and settings of case `name`."""
    source = scenario.source
    case = scenario.case(name)
    base = scenario.base_dir
    sim, noise = scenario.simulation, scenario.noise
    plant_model = build_model(scenario.plant, base, f"{source} [plant]")
    ctrl_model = build_model(scenario.controller, base, f"{source} [controller]")
    n = plant_model.n_joints
    if ctrl_model.n_joints != n:
        raise ConfigError(
            f"{source}: the plant model has {n} joints but the controller model has "
            f"{ctrl_model.n_joints}"
        )
    registry = scenario.kinds()
    reference = build_reference(scenario.reference, n, f"{source} [reference]", registry)
    disturbance = build_disturbance(scenario.disturbance, plant_model, source, registry)
    plant = build_plant(scenario.plant, plant_model, disturbance, sim, base, source)
    where = f"{source} [cases.{name}]"
    ctx = BuildContext(
        n=n,
        model=ctrl_model,
        control_period=sim.control_period,
        where=where if case.law_keys else f"{source} [controller]",
    )
    law = build_kind(registry, "law", scenario.law_for(name).table("law"), "law", ctx)
    observer = build_kind(
        registry, "observer", case.observer.table("observer"), "observer", replace(ctx, where=where)
    )
    with _context(where):
        controller = DisturbanceCompensated(law, observer)
    limit = sim.torque_limit
    _length(_limit_origin(scenario), "torque_limit", limit, n)
    sensing, actuation = build_stages(
        scenario.sensing, scenario.actuation, plant_model, registry, source
    )
    _length(f"{source} [noise]", "position_std", noise.position_std, n)
    _length(f"{source} [noise]", "velocity_std", noise.velocity_std, n)
    with _context(f"{source} [simulation]"):
        settings = SimulationSettings(
            duration=sim.duration,
            control_period=sim.control_period,
            noise=SensorNoise(
                _tuple(noise.position_std), _tuple(noise.velocity_std), int(noise.seed)
            ),
            torque_limit=None if limit == [] else _tuple(limit),
            state_bound=sim.state_bound,
            sensing=sensing,
            actuation=actuation,
            observer_torque=sim.observer_torque,
        )
        if isinstance(plant, RigidBodyPlant):
            check_run_size(settings, n, plant.step)
    if not isinstance(plant, RigidBodyPlant):
        _check_mujoco_plant(scenario, plant, settings, n, registry)
    return Case(
        name, plant, controller, reference, settings, sim.mode, sim.path, scenario.name, source
    )


def _check_mujoco_plant(
    scenario: Scenario, plant: Any, settings: SimulationSettings, n: int, registry: Any
) -> None:
    """What `simulate` would refuse about a MuJoCo plant, refused here naming the keys: its
    step (`timestep`, or `plant_step` when timestep = 0) against the control period, and
    terms whose state only ndob's RK4 plant advances (LuGre, Dahl: `step` kernels)."""
    from ndob.disturbances.base import terms_of
    from ndob.engine.spec import _check_plant_hooks

    source = scenario.source
    if scenario.plant.timestep:
        where, name = f"{source} [plant]", "timestep"
    else:
        where, name = f"{source} [simulation]", "plant_step"
    with _context(where):
        check_run_size(settings, n, plant.step, name)
    for i, spec in enumerate(scenario.disturbance):
        at = f"{source} [[disturbance]] #{i + 1} ({spec.kind})"
        for term in terms_of(build_disturbance([spec], plant.model, source, registry)):
            try:
                _check_plant_hooks(term, plant)
            except ConfigError as exc:
                raise ConfigError(
                    f"{at}: {exc}; [plant] backend = 'mujoco' cannot run it: set [plant] "
                    "backend = 'ndob' (with [simulation] integrator = 'rk4'), or use a "
                    "stateless friction kind (stribeck)"
                ) from exc


def build_stages(
    sensing: Stages, actuation: Stages, model: Any, registry: Any, source: str = "<scenario>"
) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The enabled stages of [sensing] and [actuation] for the plant's `model`."""
    from ndob.sensing.presets import build_stages as build

    return (
        build("sensing", sensing.enabled(), model, registry, source),
        build("actuation", actuation.enabled(), model, registry, source),
    )


def _limit_origin(scenario: Scenario) -> str:
    """Where [simulation] torque_limit came from: the file, or an [actuation] preset."""
    from ndob.sensing.presets import PRESETS

    source = scenario.source
    name = scenario.actuation.preset
    chosen = PRESETS.get(name)
    limit = scenario.simulation.torque_limit
    if chosen is not None and chosen.torque_limit and list(chosen.torque_limit) == limit:
        return f"{source} [actuation] preset {name!r}"
    return f"{source} [simulation]"


def _tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def build_plant(
    robot: RobotSpec,
    model: Manipulator,
    disturbance: Any,
    sim: SimulationSpec,
    base: str,
    source: str = "<scenario>",
) -> Plant:
    """The plant of a scenario's `[plant]`: a `RigidBodyPlant` of `model` at the simulation's
    plant step and integrator, or, for `backend = "mujoco"`, a `MujocoPlant` of the MJCF or
    URDF file (resolved against `base`); errors name `source` and the section."""
    where = f"{source} [plant]"
    if robot.backend == "mujoco":
        from ndob.simulation.mujoco_plant import MujocoPlant

        options = {
            "disturbance": disturbance,
            "timestep": robot.timestep or sim.plant_step,
            "friction": robot.friction,
        }
        with _context(where):
            if robot.urdf:
                return MujocoPlant.from_urdf(
                    _resolve(base, robot.urdf), tool_frame=robot.tool_frame or None, **options
                )
            if not robot.mjcf:
                raise ConfigError("backend = 'mujoco' needs an mjcf or a urdf file")
            if robot.mjcf.lower().endswith(".urdf"):
                raise ConfigError(f"mjcf = {robot.mjcf!r} is a URDF; give it as urdf = ... instead")
            return MujocoPlant.from_mjcf(
                _resolve(base, robot.mjcf), tool_site_or_body=robot.tool_frame or None, **options
            )
    with _context(where):
        return RigidBodyPlant(model, disturbance, step=sim.plant_step, integrator=sim.integrator)


def run_case(scenario: Scenario, name: str) -> SimulationResult:
    """Build and run one case; a diverged run returns its partial result flagged `diverged`."""
    return run_built(build_case(scenario, name))


def run_built(case: Case) -> SimulationResult:
    """Run a built case; a diverged run returns its partial result flagged `diverged`.

    A case predicted unstable by a sampled-data check runs anyway (`unstable="run"`): a
    study reports it as diverged, with the prediction, and its other cases still run."""
    meta = {"scenario": case.scenario, "case": case.name, "source": case.source}
    try:
        return simulate(
            case.plant,
            case.controller,
            case.reference,
            case.settings,
            path=case.path,  # type: ignore[arg-type]
            mode=case.mode,  # type: ignore[arg-type]
            metadata=meta,
            unstable="run",
        )
    except SimulationDiverged as exc:
        partial: SimulationResult = exc.partial
        return partial
