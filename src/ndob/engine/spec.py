"""Pack a closed loop into the flat arrays of `ndob.engine.layout`, with its structure.

`pack_loop(plant, controller, reference, settings)` returns a `LoopSpec`: the arrays, the
initial state, the stages' random draws, and the loop's `Structure` — which component
kinds fill which slots, and the few facts that change the generated code (shared models,
what each component needs, state sizes). Numbers are never part of the structure, so one
compiled loop serves every sample of a Monte Carlo; nor is whether the controller's model
equals the plant's (`H_EXACT`, a run-time branch), so a study with model mismatch shares
the loop of the nominal cases.

Slots, in order: the plant's model, the law's model, the observer's model (unless it is
the law's), each disturbance term, the reference, the law, the observer, each sensor
stage, each command stage.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ndob._validate import FloatArray, as_vector
from ndob.analysis.metrics import MIN_STRETCH_SAMPLES
from ndob.contracts import (
    ControlLaw,
    Disturbance,
    Observer,
    Packed,
    Reference,
)
from ndob.engine import layout as L
from ndob.errors import ConfigError, UnstableSampledLoop


@dataclass(frozen=True)
class Slot:
    """One component of the loop: its role, the object, its arrays."""

    role: str  # plant_model law_model obs_model term reference law observer sensor command
    component: Any
    packed: Packed

    @property
    def kind(self) -> tuple[Any, ...]:
        """What the generated code depends on: the class and its kernels, by name."""
        cls = type(self.component)
        names = tuple(_function_name(k) for k in self.component.kernels)
        return (self.role, f"{cls.__module__}.{cls.__qualname__}", names, self.packed.state > 0)


def _function_name(kernel: Any) -> Any:
    if kernel is None or isinstance(kernel, str):
        return kernel
    func = getattr(kernel, "py_func", kernel)
    return (func.__module__, func.__qualname__)


@dataclass(frozen=True)
class Structure:
    """The shape of a loop: everything its generated code depends on (see module docs)."""

    n: int
    kinds: tuple[Any, ...]
    shared_model: bool
    law_needs: frozenset[str]
    obs_needs: frozenset[str]
    n_terms: int
    n_sensors: int
    n_commands: int
    nz: int = 0  # the disturbance terms' states
    nxo: int = 0  # the observer's state

    def key(self) -> tuple[Any, ...]:
        return (
            self.n,
            self.nz,
            self.nxo,
            self.kinds,
            self.shared_model,
            tuple(sorted(self.law_needs)),
            tuple(sorted(self.obs_needs)),
        )


@dataclass(frozen=True, eq=False)
class LoopSpec:
    """A closed loop as arrays (see module docs and `ndob.engine.layout`)."""

    structure: Structure
    slots: tuple[Slot, ...]
    ints: np.ndarray
    floats: FloatArray
    initial_position: FloatArray
    initial_velocity: FloatArray
    initial_disturbance_state: FloatArray
    stage_seeds: tuple[tuple[int, int], ...] = field(default=())  # (seed, randoms) per stage
    #: Predictions that the loop is unstable, kept when packed with `unstable="run"`.
    warnings: tuple[str, ...] = field(default=())

    @property
    def n_joints(self) -> int:
        return int(self.ints[L.H_N])

    @property
    def steps(self) -> int:
        return int(self.ints[L.H_STEPS])

    def randoms(self) -> FloatArray:
        """(N + 1, H_NR) standard normal draws, each stage's from its own seed, in order."""
        steps = self.steps
        parts = [
            np.random.default_rng(seed).standard_normal((steps + 1, count))
            for seed, count in self.stage_seeds
            if count
        ]
        if not parts:
            return np.zeros((0, 0))
        return np.ascontiguousarray(np.concatenate(parts, axis=1))

    def compiled_reason(self) -> str | None:
        """Why this loop cannot be compiled (a component says so), or None."""
        return compiled_reason(self.slots)


def same_model(a: Any, b: Any) -> bool:
    """True when two models are the same object or equal (no mismatch between them)."""
    if a is b:
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


class _Arrays:
    """Growing int and float arrays; components are appended and addressed by offset."""

    def __init__(self, slots: int) -> None:
        self.ints: list[int] = [0] * (L.HEADER + L.DESCRIPTOR * slots)
        self.floats: list[float] = []
        self.workspace = 0

    def add(self, index: int, packed: Packed, x_offset: int, r_offset: int) -> None:
        d = L.HEADER + L.DESCRIPTOR * index
        f_off, i_off = len(self.floats), len(self.ints)
        self.floats.extend(float(v) for v in packed.floats)
        self.ints.extend(int(v) for v in packed.ints)
        self.ints[d : d + L.DESCRIPTOR] = [
            f_off,
            packed.floats.size,
            i_off,
            packed.ints.size,
            self.workspace,
            packed.workspace,
            x_offset,
            packed.state,
            r_offset,
            packed.randoms,
        ]
        self.workspace += packed.workspace

    def f(self, values: Sequence[float]) -> int:
        offset = len(self.floats)
        self.floats.extend(float(v) for v in values)
        return offset


def _check(obj: Any, base: type, what: str) -> None:
    if not isinstance(obj, base):
        raise ConfigError(
            f"the {what} {type(obj).__name__} is not an ndob component (a subclass of "
            f"ndob.contracts.{base.__name__}); see ndob.contracts for how to write one"
        )


def _check_plant_hooks(term: Any, plant: Any) -> None:
    """Refuse a term whose `step` or `hold` kernel the plant would not run (ndob.contracts)."""
    kernels = term.kernels
    python_driven = hasattr(plant, "advance")  # MuJoCo: Python steps the physics
    name = type(term).__name__
    if getattr(kernels, "step", None) is not None and (
        python_driven or getattr(plant, "integrator", "rk4") != "rk4"
    ):
        raise ConfigError(
            f"{name} advances its state once per RK4 plant step (its `step` kernel), which "
            "only ndob's RigidBodyPlant with integrator='rk4' runs"
        )
    if getattr(kernels, "hold", None) is not None and python_driven:
        raise ConfigError(
            f"{name}'s sticking forces (its `hold` kernel) are resolved by ndob's "
            "RigidBodyPlant only; a MuJoCo plant holds joints at rest with its own "
            "frictionloss (a StribeckFriction, stick_window = 0, with friction='mujoco')"
        )


class _Memo:
    """`pack_loop`'s reuse of earlier results for the same objects (kept alive in the memo,
    so an id is never reused while its entry exists)."""

    def __init__(self, store: dict[Any, Any] | None) -> None:
        self.store = store

    def __call__(self, pack: Any, owner: Any, *args: Any) -> Packed:
        if self.store is None:
            return pack(*args)  # type: ignore[no-any-return]
        key = ("pack", id(owner), args)
        hit = self.store.get(key)
        if hit is None or hit[0] is not owner:
            hit = (owner, pack(*args))
            self.store[key] = hit
        return hit[1]  # type: ignore[no-any-return]

    def check(
        self, hook: Any, owner: Any, law: Any, settings: Any, q0: FloatArray, run: bool
    ) -> str | None:
        """Run a component's `check_loop`; with `run`, an `UnstableSampledLoop` becomes the
        returned warning instead of an error (any other refusal still raises)."""
        key = ("check", id(owner), id(law), id(settings), q0.tobytes(), run)
        hit = None if self.store is None else self.store.get(key)
        if hit is not None and hit[0] is owner and hit[1] is law and hit[2] is settings:
            return hit[3]  # type: ignore[no-any-return]
        warning = None
        try:
            hook(law, settings, q0)  # raises for a refused loop: nothing is stored then
        except UnstableSampledLoop as exc:
            if not run:
                raise
            warning = str(exc)
        if self.store is not None:
            self.store[key] = (owner, law, settings, warning)
        return warning


def pack_loop(
    plant: Any,
    controller: Any,
    reference: Any,
    settings: Any,
    initial_position: Any = None,
    initial_velocity: Any = None,
    memo: dict[Any, Any] | None = None,
    unstable: str = "refuse",
) -> LoopSpec:
    """The `LoopSpec` of a closed loop (see module docs); raises `ConfigError` if invalid.

    `memo` (a dict kept across calls) reuses what an earlier call packed and checked for
    the *same objects*: a batch whose samples share a controller packs it once.
    `unstable`: "refuse" raises `UnstableSampledLoop` for a loop a component predicts
    unstable (`check_loop`); "run" packs it anyway with the prediction in `warnings`.
    """
    if unstable not in ("refuse", "run"):
        raise ConfigError(f"unstable must be 'refuse' or 'run', got {unstable!r}")
    cache = _Memo(memo)
    from ndob.disturbances.base import terms_of
    from ndob.models.base import as_model
    from ndob.sensing import stages_of

    law, observer = controller.law, controller.observer
    model = as_model(plant.model, "plant model")
    _check(law, ControlLaw, "control law")
    law_model = as_model(law.model, "control law's model")
    _check(observer, Observer, "observer")
    _check(reference, Reference, "reference")
    n = model.n_joints
    for label, count in (("controller", law_model.n_joints), ("reference", reference.n_joints)):
        if count != n:
            raise ConfigError(
                f"the plant has {n} joints but the {label} has {count}; make them agree"
            )
    if observer.n_joints != n:
        raise ConfigError(f"the plant has {n} joints but the observer has {observer.n_joints}")
    terms = terms_of(plant.disturbance)
    for term in terms:
        _check(term, Disturbance, "disturbance term")
        _check_plant_hooks(term, plant)
    obs_model = observer.observer_model
    if obs_model is not None:
        obs_model = as_model(obs_model, "observer's model")
    shared = obs_model is None or same_model(obs_model, law_model)
    sample_time = getattr(observer, "sample_time", None)
    if sample_time is not None and abs(sample_time - settings.control_period) > 1e-12 * sample_time:
        raise ConfigError(
            f"the observer's sample_time ({sample_time:g} s) differs from the control period "
            f"({settings.control_period:g} s); leave it out or make them equal"
        )
    sensors, commands = stages_of(settings, n)
    frames = sorted({f for t in terms if (f := t.frame_name()) not in (None, "tool")})
    slot_of = {"tool": 0, **{f: k + 1 for k, f in enumerate(frames)}}
    slots: list[Slot] = [
        Slot("plant_model", model, cache(model.pack, model, tuple(frames))),
        Slot("law_model", law_model, cache(law_model.pack, law_model)),
    ]
    if not shared:
        slots.append(Slot("obs_model", obs_model, cache(obs_model.pack, obs_model)))  # type: ignore[union-attr]
    slots += [
        Slot("term", t, cache(t.pack, t, n, slot_of.get(t.frame_name() or "tool", 0)))
        for t in terms
    ]
    slots += [
        Slot("reference", reference, cache(reference.pack, reference)),
        Slot("law", law, cache(law.pack, law)),
        Slot("observer", observer, cache(observer.pack, observer)),
    ]
    slots += [Slot("sensor", s, cache(s.pack, s, n)) for s in sensors]
    slots += [Slot("command", c, cache(c.pack, c, n)) for c in commands]

    arrays = _Arrays(len(slots))
    offsets = {"term": 0, "observer": 0, "stage": 0, "randoms": 0}
    for index, slot in enumerate(slots):
        group = "stage" if slot.role in ("sensor", "command") else slot.role
        x_off = offsets.get(group, 0)
        if group in offsets:
            offsets[group] += slot.packed.state
        arrays.add(index, slot.packed, x_off, offsets["randoms"])
        offsets["randoms"] += slot.packed.randoms

    duration = settings.duration
    breaks = sorted(set(plant.breakpoints(duration)))
    header = {
        L.H_N: n,
        L.H_STEPS: settings.n_samples,
        L.H_NBREAK: len(breaks),
        L.H_FBREAK: arrays.f(breaks),
        L.H_FSET: arrays.f((settings.control_period, plant.step, settings.state_bound)),
        L.H_MIN_STRETCH: MIN_STRETCH_SAMPLES,
        L.H_NZ: offsets["term"],
        L.H_NXO: offsets["observer"],
        L.H_NXS: offsets["stage"],
        L.H_NR: offsets["randoms"],
        L.H_NWS: arrays.workspace,
        L.H_EXACT: int(same_model(model, law_model)),
        L.H_OBS_COMMANDED: int(settings.observer_torque == "commanded"),
    }
    for slot_index, value in header.items():
        arrays.ints[slot_index] = int(value)
    structure = Structure(
        n=n,
        kinds=tuple(s.kind for s in slots),
        shared_model=shared,
        law_needs=law.needs | (observer.needs if shared else frozenset()),
        obs_needs=frozenset() if shared else observer.needs,
        n_terms=len(terms),
        n_sensors=len(sensors),
        n_commands=len(commands),
        nz=offsets["term"],
        nxo=offsets["observer"],
    )
    q0, dq0 = initial_state(reference, n, initial_position, initial_velocity)
    warnings = []
    for component in (law, observer):
        hook = getattr(component, "check_loop", None)
        if hook is not None:
            warning = cache.check(hook, component, law, settings, q0, unstable == "run")
            if warning is not None:
                warnings.append(warning)
    for term in terms:  # a term the plant's integrator cannot carry at its step
        plant_check = getattr(term, "check_plant", None)
        if plant_check is not None:
            try:
                plant_check(model, plant.step, q0)
            except UnstableSampledLoop as exc:
                if unstable != "run":
                    raise
                warnings.append(str(exc))
    z0 = np.concatenate([t.initial_state(n) for t in terms] or [np.zeros(0)])
    stage_seeds = tuple(
        (int(getattr(s.component, "seed", 0)), s.packed.randoms)
        for s in slots
        if s.role in ("sensor", "command")
    )
    return LoopSpec(
        structure=structure,
        slots=tuple(slots),
        ints=np.array(arrays.ints, dtype=np.int64),
        floats=np.array(arrays.floats, dtype=float),
        initial_position=q0,
        initial_velocity=dq0,
        initial_disturbance_state=z0,
        stage_seeds=stage_seeds,
        warnings=tuple(warnings),
    )


def initial_state(
    reference: Reference,
    n: int,
    initial_position: Any = None,
    initial_velocity: Any = None,
) -> tuple[FloatArray, FloatArray]:
    """(q(0), q̇(0)): on the reference unless given (q̇(0) = 0 for a square wave)."""
    ref0 = reference.evaluate(0.0)
    q = (
        np.array(ref0.position, dtype=float)
        if initial_position is None
        else as_vector(initial_position, n, "initial position")
    )
    dq = (
        np.array(ref0.velocity, dtype=float)
        if initial_velocity is None
        else as_vector(initial_velocity, n, "initial velocity")
    )
    return q, dq


def compiled_reason(slots: Sequence[Slot]) -> str | None:
    """Why a structure of these slots cannot be compiled (the first component that says
    so, by its `compiled_reason`), or None: the closed loop's and the replay's rule."""
    for slot in slots:
        why = type(slot.component).compiled_reason
        if why is not None:
            return f"{slot.role} {type(slot.component).__name__}: {why}"
    return None
