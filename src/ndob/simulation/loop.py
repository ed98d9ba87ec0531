"""The sampled-data closed loop: a continuous plant and a digital controller.

At every control instant t_k = k T (k = 0..N):

1. the controller measures q, q̇ (plus sensor noise) and an acceleration estimate
   (backward difference of measured q̇, zero at k = 0);
2. it reads the reference and computes τ_k = law(sample) − τ̂_d(x_k);
3. the observer state advances one forward-Euler step, x_{k+1} = x_k + T ẋ;
4. the plant is integrated over [t_k, t_{k+1}] with τ_k held (zero-order hold), splitting the
   interval at the plant's breakpoints (payload switches).

Reference discontinuities need no split of the plant: the reference only reaches the plant
through τ_k, which is constant over the interval. The initial state is q(0) = q_d(0),
q̇(0) = q̇_d(0) unless given: on the reference, which for square waves and steps is
q̇(0) = 0 as NOTES.md §6 asks.
"""

from __future__ import annotations

import numpy as np

from ndob._validate import FloatArray, as_vector
from ndob.analysis.lyapunov import lyapunov
from ndob.controllers.compensated import DisturbanceCompensated
from ndob.controllers.laws import ComputedTorque
from ndob.errors import ConfigError, SimulationDiverged
from ndob.observers.nonlinear import PaperObserver
from ndob.references import Reference
from ndob.results import SimulationResult
from ndob.sample import Sample
from ndob.simulation.plant import Plant
from ndob.simulation.settings import SimulationSettings


def same_model(plant: Plant, controller: DisturbanceCompensated) -> bool:
    """True when the controller's model equals the plant's (no mismatch to account for)."""
    a, b = plant.model, controller.model
    if a is b:
        return True
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


class _Recorder:
    """Preallocated arrays for the N + 1 control instants."""

    def __init__(self, count: int, n: int) -> None:
        self.t = np.zeros(count)
        self.arrays = {
            k: np.zeros((count, n)) for k in ("q", "dq", "q_d", "dq_d", "tau", "tau_d", "tau_hat")
        }
        self.count = 0

    def record(self, t: float, **values: FloatArray) -> None:
        k = self.count
        self.t[k] = t
        for name, value in values.items():
            self.arrays[name][k] = value
        self.count += 1


def _check(
    t: float, q: FloatArray, dq: FloatArray, state: FloatArray, bound: float, names: tuple[str, ...]
) -> str | None:
    for label, values in (("q", q), ("dq", dq)):
        bad = np.flatnonzero(~np.isfinite(values) | (np.abs(values) > bound))
        if bad.size:
            j = int(bad[0])
            return f"{label}[{names[j]}] = {values[j]:.3g} at t = {t:.6g} s"
    if not np.all(np.isfinite(state)):
        return f"observer state is non-finite at t = {t:.6g} s"
    return None


def initial_state(
    reference: Reference,
    n: int,
    initial_position: FloatArray | None = None,
    initial_velocity: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(q(0), q̇(0)): on the reference unless given (see the module docs)."""
    ref0 = reference.evaluate(0.0)
    q = (
        ref0.position.copy()
        if initial_position is None
        else as_vector(initial_position, n, "initial position")
    )
    dq = (
        ref0.velocity.copy()
        if initial_velocity is None
        else as_vector(initial_velocity, n, "initial velocity")
    )
    return q, dq


def simulate(
    plant: Plant,
    controller: DisturbanceCompensated,
    reference: Reference,
    settings: SimulationSettings,
    initial_position: FloatArray | None = None,
    initial_velocity: FloatArray | None = None,
    metadata: dict[str, object] | None = None,
) -> SimulationResult:
    """Run the sampled-data closed loop and return its labelled result.

    Raises `SimulationDiverged` (with `.partial`, the result up to the last good sample)
    when the state turns non-finite or exceeds `settings.state_bound`.
    """
    model = plant.model
    n = model.n_joints
    for label, count in (("controller", controller.n_joints), ("reference", reference.n_joints)):
        if count != n:
            raise ConfigError(
                f"the plant has {n} joints but the {label} has {count}; make them agree"
            )
    period = settings.control_period
    steps = settings.n_samples
    if hasattr(plant, "prepare"):
        plant.prepare(settings.duration)
    limit = (
        None
        if settings.torque_limit is None
        else as_vector(settings.torque_limit, n, "torque_limit")
    )
    rng = np.random.default_rng(settings.noise.seed)
    pos_std = as_vector(settings.noise.position_std, n, "position noise std")
    vel_std = as_vector(settings.noise.velocity_std, n, "velocity noise std")
    noisy = settings.noise.enabled
    exact_disturbance = same_model(plant, controller)

    ref0 = reference.evaluate(0.0)
    q, dq = initial_state(reference, n, initial_position, initial_velocity)
    rec = _Recorder(steps + 1, n)
    names = model.joint_names
    dq_prev: FloatArray | None = None
    state = np.zeros(0)
    failure: str | None = None

    for k in range(steps + 1):
        t = k * period
        if noisy:
            q_meas = q + pos_std * rng.standard_normal(n)
            dq_meas = dq + vel_std * rng.standard_normal(n)
        else:
            q_meas, dq_meas = q, dq
        ddq_est = np.zeros(n) if dq_prev is None else (dq_meas - dq_prev) / period
        dq_prev = dq_meas
        ref = ref0 if k == 0 else reference.evaluate(t)
        sample = Sample(t, q_meas, dq_meas, ddq_est, ref.position, ref.velocity, ref.acceleration)
        if k == 0:
            state = controller.initial_state(sample)
        out = controller.output(state, sample)
        tau = out.torque if limit is None else np.clip(out.torque, -limit, limit)
        tau_d = plant.disturbance_torque(t, q, dq)
        if not exact_disturbance:
            # What the controller's model cannot see: τ_d,eff = M̂ q̈ + Ĉq̇ + Ĝ − τ.
            ddq = plant.acceleration(t, q, dq, tau)
            tau_d = (
                controller.model.mass_matrix(q) @ ddq + controller.model.bias_forces(q, dq) - tau
            )
        rec.record(
            t,
            q=q,
            dq=dq,
            q_d=ref.position,
            dq_d=ref.velocity,
            tau=tau,
            tau_d=tau_d,
            tau_hat=out.disturbance_estimate,
        )
        if k == steps:
            break
        state = controller.update(state, sample, tau, period)
        q, dq = plant.advance(t, t + period, q, dq, tau)
        failure = _check(t + period, q, dq, state, settings.state_bound, names)
        if failure is not None:
            break

    result = _assemble(rec, plant, controller, settings, metadata, failure)
    if failure is not None:
        raise diverged(failure, float(rec.t[rec.count - 1] + period), result)
    return result


def diverged(failure: str, time: float, partial: SimulationResult) -> SimulationDiverged:
    """The error a diverged sampled-data run raises (Python and compiled paths alike)."""
    return SimulationDiverged(
        f"simulation diverged: {failure}. Lower the gains, shorten the control period or "
        "check the model; the partial result is kept in .partial",
        time=time,
        variable=failure.split(" ")[0],
        partial=partial,
    )


def _assemble(
    rec: _Recorder,
    plant: Plant,
    controller: DisturbanceCompensated,
    settings: SimulationSettings,
    metadata: dict[str, object] | None,
    failure: str | None,
) -> SimulationResult:
    count = rec.count
    a = {k: v[:count] for k, v in rec.arrays.items()}
    v_series = np.full(count, np.nan)
    law, observer = controller.law, controller.observer
    if isinstance(observer, PaperObserver) and isinstance(law, ComputedTorque):
        v_series = lyapunov(
            a["q_d"] - a["q"],
            a["dq_d"] - a["dq"],
            a["tau_d"] - a["tau_hat"],
            law.kp,
            law.kv,
            observer.gamma,
        )
    model = plant.model
    meta: dict[str, object] = {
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
        "mode": "sampled",
    }
    meta.update(metadata or {})
    return SimulationResult(
        t=rec.t[:count].copy(),
        lyapunov=v_series,
        joint_names=model.joint_names,
        joint_kinds=tuple(k.value for k in model.joint_kinds),
        metadata=meta,
        diverged=failure is not None,
        error=failure,
        **a,
    )
