"""Lower a closed loop's objects to the flat spec of `ndob.fast.layout`, or say why not.

`lower(plant, controller, reference, settings)` returns a `LoweredLoop` (the spec plus what
the Python wrapper needs: initial state, noise seed) or an `Unsupported` with the reason.
Only *exact* types are lowered: a subclass may override any method, so it is left to the
Python path. Per-joint arrays of length 1 broadcast to n, as they do in numpy.

Float blocks per component (offsets are recorded in the int blocks):

| component           | floats                                                     |
|---------------------|------------------------------------------------------------|
| `StribeckFriction`  | ε (0 when sgn is exact), F_c, F_s, F_v, 1 / v_s² (n each)   |
| `EndEffectorWrench` | switch times (m), wrenches (m × 6)                          |
| `ConstantTorque`    | value (n)                                                  |
| `StepTorque`        | time, before (n), after (n)                                |
| `SinusoidalTorque`  | amplitude, frequency, phase, offset (n each)               |
| `SquareWave`        | amplitude, period, offset (n each)                         |
| `Step`              | initial, final, time (n each)                              |
| `Sinusoid`          | amplitude, frequency, phase, offset (n each)               |
| `Quintic`           | start (n), goal (n), t_start, duration                     |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ndob import disturbances as dist
from ndob import references as refs
from ndob._validate import FloatArray, as_vector
from ndob.analysis.metrics import MIN_STRETCH_SAMPLES
from ndob.controllers.compensated import DisturbanceCompensated
from ndob.controllers.laws import ComputedTorque, PDGravity
from ndob.errors import ConfigError
from ndob.fast import layout as L
from ndob.models.planar import PlanarArm
from ndob.models.scara import Scara
from ndob.observers import AccelerationObserver, MomentumObserver, NoObserver, PaperObserver
from ndob.simulation.loop import initial_state, same_model
from ndob.simulation.plant import RigidBodyPlant
from ndob.simulation.settings import SimulationSettings


@dataclass(frozen=True)
class Unsupported:
    """The compiled path cannot run this configuration, and why."""

    reason: str


@dataclass(frozen=True)
class LoweredLoop:
    """A closed loop as flat arrays, ready for `run_single` or stacking for `run_batch`."""

    ints: np.ndarray
    floats: FloatArray
    initial_position: FloatArray
    initial_velocity: FloatArray
    noisy: bool
    seed: int

    @property
    def n_joints(self) -> int:
        return int(self.ints[L.H_N])

    @property
    def steps(self) -> int:
        return int(self.ints[L.H_STEPS])

    def noise(self) -> FloatArray:
        """ξ_k, ζ_k as (N + 1, 2, n), drawn in the Python loop's order (empty without noise)."""
        n = self.n_joints
        if not self.noisy:
            return np.zeros((0, 2, n))
        # One call per instant (position, then velocity) draws the same stream as one big call.
        return np.random.default_rng(self.seed).standard_normal((self.steps + 1, 2, n))


class _Spec:
    """Growing int and float arrays; blocks are appended and addressed by offset."""

    def __init__(self) -> None:
        self.ints: list[int] = [0] * L.HEADER
        self.floats: list[float] = []

    def f(self, *arrays: object) -> int:
        offset = len(self.floats)
        for a in arrays:
            self.floats.extend(float(x) for x in np.ravel(np.asarray(a, dtype=float)))
        return offset

    def i(self, *values: int) -> int:
        offset = len(self.ints)
        self.ints.extend(int(v) for v in values)
        return offset


class _Reject(Exception):
    pass


def _per_joint(value: object, n: int, what: str) -> FloatArray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or arr.shape[0] not in (1, n):
        raise _Reject(f"{what} has {arr.shape} entries for {n} joints")
    return np.broadcast_to(arr, (n,)).astype(float)


def _model(spec: _Spec, model: object, n: int, role: str) -> int:
    if type(model) is Scara:
        p = model.p
        c = model.constants
        form = L.CORIOLIS_PRINTED if model.coriolis_form == "printed" else L.CORIOLIS_CHRISTOFFEL
        return spec.i(L.MODEL_SCARA, spec.f(p, (c.a1, c.a2, c.g)), form)
    if type(model) is PlanarArm:
        flag = 1.0 if model.gravity_in_plane else 0.0
        arrays = (model.inertias, model._l, model._mu, model._w)
        return spec.i(L.MODEL_PLANAR, spec.f((flag, model.g), *arrays), L.CORIOLIS_CHRISTOFFEL)
    raise _Reject(
        f"the {role} model {type(model).__name__} has no compiled form (Scara, PlanarArm only)"
    )


def _terms(disturbance: object) -> list[object]:
    if type(disturbance) is dist.NoDisturbance:
        return []
    if type(disturbance) is dist.DisturbanceSum:
        return [t for term in disturbance.terms for t in _terms(term)]
    return [disturbance]


def _disturbance(spec: _Spec, disturbance: object, n: int) -> int:
    rows: list[tuple[int, int, int]] = []
    for term in _terms(disturbance):
        kind = type(term)
        if kind is dist.StribeckFriction:
            eps = term.smooth_epsilon
            arrays = [
                _per_joint(a, n, "friction") for a in (term.coulomb, term.static, term.viscous)
            ]
            inv = _per_joint(term._inv_vs2, n, "friction")  # type: ignore[attr-defined]
            rows.append(
                (L.DIST_FRICTION, spec.f((eps or 0.0,), *arrays, inv), 0 if eps is None else 1)
            )
        elif kind is dist.EndEffectorWrench:
            table = term._table  # type: ignore[attr-defined]
            rows.append((L.DIST_WRENCH, spec.f(term.times, table), len(term.times)))
        elif kind is dist.ConstantTorque:
            rows.append((L.DIST_CONSTANT, spec.f(_per_joint(term.value, n, "constant torque")), 0))
        elif kind is dist.StepTorque:
            before, after = (_per_joint(v, n, "step torque") for v in (term.before, term.after))
            rows.append((L.DIST_STEP, spec.f((term.time,), before, after), 0))
        elif kind is dist.SinusoidalTorque:
            parts = (term.amplitude, term.frequency, term.phase, term.offset)
            arrays = [_per_joint(v, n, "sinusoidal torque") for v in parts]
            rows.append((L.DIST_SINUSOID, spec.f(*arrays), 0))
        else:
            raise _Reject(f"disturbance {kind.__name__} has no compiled form")
    return spec.i(len(rows), *(v for row in rows for v in row))


def _reference(spec: _Spec, reference: object, n: int) -> int:
    kind = type(reference)
    table = {
        refs.SquareWave: (L.REF_SQUARE, ("amplitude", "period", "offset")),
        refs.Step: (L.REF_STEP, ("initial", "final", "time")),
        refs.Sinusoid: (L.REF_SINUSOID, ("amplitude", "frequency", "phase", "offset")),
    }
    if kind in table:
        code, names = table[kind]
        arrays = [_per_joint(getattr(reference, a), n, f"reference {a}") for a in names]
        return spec.i(code, spec.f(*arrays))
    if kind is refs.Quintic:
        start, goal = (_per_joint(v, n, "quintic") for v in (reference.start, reference.goal))
        return spec.i(L.REF_QUINTIC, spec.f(start, goal, (reference.t_start, reference.duration)))
    raise _Reject(f"reference {kind.__name__} has no compiled form")


def _law(spec: _Spec, law: object) -> int:
    codes = {ComputedTorque: L.LAW_COMPUTED_TORQUE, PDGravity: L.LAW_PD_GRAVITY}
    if type(law) not in codes:
        raise _Reject(f"control law {type(law).__name__} has no compiled form")
    return spec.i(codes[type(law)], spec.f(law.kp, law.kv))


def _observer(spec: _Spec, observer: object) -> int:
    kind = type(observer)
    if kind is NoObserver:
        return spec.i(L.OBS_NONE, 0, 0)
    if kind is PaperObserver:
        if observer.discretization != "euler":  # type: ignore[attr-defined]
            raise _Reject("the implicit observer update has no compiled form")
        sign = -1 if observer.coupling_sign == "corrected" else 1
        return spec.i(L.OBS_PAPER, spec.f((observer.alpha, observer.gamma)), sign)
    if kind is AccelerationObserver:
        return spec.i(L.OBS_ACCELERATION, spec.f(observer.gain), 0)
    if kind is MomentumObserver:
        return spec.i(L.OBS_MOMENTUM, spec.f(observer.gain), 0)
    raise _Reject(
        f"observer {kind.__name__} has no compiled form (it may hold arbitrary Python callables)"
    )


def check_joint_counts(plant: object, controller: DisturbanceCompensated, reference: object) -> int:
    """n, raising the Python loop's `ConfigError` when the parts disagree."""
    n = plant.model.n_joints  # type: ignore[attr-defined]
    for label, count in (("controller", controller.n_joints), ("reference", reference.n_joints)):  # type: ignore[attr-defined]
        if count != n:
            raise ConfigError(
                f"the plant has {n} joints but the {label} has {count}; make them agree"
            )
    return int(n)


def lower(
    plant: object,
    controller: object,
    reference: object,
    settings: SimulationSettings,
    initial_position: FloatArray | None = None,
    initial_velocity: FloatArray | None = None,
) -> LoweredLoop | Unsupported:
    """The spec of this closed loop, or why it cannot be compiled.

    Raises what the Python loop raises for an invalid configuration (`ConfigError`,
    `ShapeError`), so both paths reject the same inputs the same way.
    """
    if type(plant) is not RigidBodyPlant:
        return Unsupported(f"plant {type(plant).__name__} is not ndob's RigidBodyPlant")
    if plant.integrator != "rk4":
        return Unsupported(f"plant integrator {plant.integrator!r} (only 'rk4' is compiled)")
    if type(controller) is not DisturbanceCompensated:
        return Unsupported(f"controller {type(controller).__name__} is not DisturbanceCompensated")
    n = check_joint_counts(plant, controller, reference)
    spec = _Spec()
    try:
        header = {
            L.H_PLANT: _model(spec, plant.model, n, "plant"),
            L.H_LAW_MODEL: _model(spec, controller.law.model, n, "controller"),
            L.H_DIST: _disturbance(spec, plant.disturbance, n),
            L.H_REF: _reference(spec, reference, n),
            L.H_LAW: _law(spec, controller.law),
            L.H_OBS: _observer(spec, controller.observer),
        }
        obs_model = getattr(controller.observer, "model", controller.law.model)
        header[L.H_OBS_MODEL] = _model(spec, obs_model, n, "observer")
    except _Reject as why:
        return Unsupported(str(why))
    limit = settings.torque_limit
    noise = settings.noise
    vectors = (
        np.zeros(n) if limit is None else as_vector(limit, n, "torque_limit"),
        as_vector(noise.position_std, n, "position noise std"),
        as_vector(noise.velocity_std, n, "velocity noise std"),
    )
    breaks = sorted(set(plant.breakpoints(settings.duration)))
    header[L.H_FBREAK] = spec.f(breaks)
    header[L.H_FSET] = spec.f((settings.control_period, plant.step, settings.state_bound), *vectors)
    header.update({
        L.H_N: n,
        L.H_STEPS: settings.n_samples,
        L.H_NOISY: int(noise.enabled),
        L.H_EXACT: int(same_model(plant, controller)),
        L.H_LIMITED: int(limit is not None),
        L.H_NBREAK: len(breaks),
        L.H_MIN_STRETCH: MIN_STRETCH_SAMPLES,
    })  # fmt: skip
    for slot, value in header.items():
        spec.ints[slot] = int(value)
    q0, dq0 = initial_state(reference, n, initial_position, initial_velocity)  # type: ignore[arg-type]
    return LoweredLoop(
        ints=np.array(spec.ints, dtype=np.int64),
        floats=np.array(spec.floats, dtype=float),
        initial_position=np.asarray(q0, dtype=float),
        initial_velocity=np.asarray(dq0, dtype=float),
        noisy=bool(noise.enabled),
        seed=int(noise.seed),
    )
