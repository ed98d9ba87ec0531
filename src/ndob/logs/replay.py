"""`replay(log, model, observers)`: what each observer would have estimated on a log.

Every observer runs through its own kernels, composed with the replay skeleton
(`ndob.engine.replay_skeleton`) into one compiled module per (model class, observer class,
velocity estimator) structure — the same kernels, called in the same order, as in the
closed loop of `ndob.simulate` (docs/data.md):

- each sample's own Δt: `estimate` (and `initial`) at t_k with t_k − t_{k−1}, `update`
  with the measured τ_k and t_{k+1} − t_k; q̈ (DDQ, the acceleration observer's input) is
  the backward difference over t_k − t_{k−1}. No default period anywhere;
- q̇ from the log, or, when the log has none, from a `ndob.sensing.VelocityEstimator`
  (its kernel, over each sample's Δt_in);
- the reference rows QD, DQD: a log has no reference, so they are set to the measured q,
  q̇ and a coupling term in the tracking error vanishes (only the paper's observer has one,
  eq. 11: replayed so, it is its open-loop part α M⁻¹ (τ_d − τ̂)). A caller that has the
  reference (a simulated run does) passes it as `reference=(q_d, q̇_d)`.

Observers given by kind name are built as a scenario builds them (the kind's keys at their
defaults, `bandwidth` ω), with the log's nominal period (`log.period`, else its median Δt,
recorded in the metadata) for the kinds whose gains need one (the Kalman observer's
`sample_time`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ndob._validate import require_positive
from ndob.contracts import Model, Observer, SensorStage
from ndob.errors import ConfigError, ShapeError
from ndob.logs.log import RobotLog
from ndob.logs.replay_result import ReplayResult
from ndob.logs.replay_spec import ReplaySpec, pack_replay

PATHS = ("auto", "compiled", "interpreted")


def replay_module(spec: ReplaySpec, path: str = "compiled") -> Any:
    """The replay functions of `spec`'s structure: the compiled module, or (`"interpreted"`)
    the same text run by Python, as a namespace with attribute access."""
    from types import SimpleNamespace

    from ndob.engine import compose

    if path == "compiled":
        reason = spec.compiled_reason()
        if reason is not None:
            raise ConfigError(f"this replay cannot be compiled: {reason}")
        return compose.compiled(spec, compose.REPLAY)
    if path == "interpreted":
        return SimpleNamespace(**compose.interpreted(spec, skeleton=compose.REPLAY))
    raise ConfigError(f"path must be one of {', '.join(PATHS)}, got {path!r}")


def tuning_period(log: RobotLog, period: float | None, needed: bool) -> tuple[float | None, str]:
    """(period, where it came from) for building observers by kind on this log: the
    caller's, else the log's nominal one; never a guess from the stamps (a `ConfigError`
    when an observer by kind needs one and neither is known)."""
    if period is not None:
        return require_positive(period, "period"), "given"
    if log.period is not None:
        return float(log.period), "the log's nominal period"
    if needed:
        raise ConfigError(
            f"the log {log.source} has no nominal period, and observers given by kind are "
            "tuned for one: give period=... in s (this log's median Δt is "
            f"{float(np.median(log.dt)):.6g} s), or set the log's rate"
        )
    return None, "none: every observer was given as an instance"


def build_observers(
    model: Model,
    observers: Mapping[str, Any] | Sequence[str],
    bandwidth: float | None,
    period: float,
    registry: Any = None,
) -> dict[str, Observer]:
    """name → Observer from instances, kind names (tuned at `bandwidth`), or kind names
    mapped to their keys ({"kalman": {"measurement": 1e-3}})."""
    from ndob.fields import fill
    from ndob.kinds import BuildContext, kind_spec
    from ndob.registry import with_plugins

    if isinstance(observers, str):
        raise ConfigError("observers must be a mapping name → Observer or a list of kind names")
    items = (
        list(observers.items())
        if isinstance(observers, Mapping)
        else [(name, None) for name in observers]
    )
    if not items:
        raise ConfigError("observers is empty; give at least one Observer or kind name")
    reg = registry or with_plugins()
    out: dict[str, Observer] = {}
    for name, value in items:
        if not isinstance(name, str) or not name:
            raise ConfigError(f"observer names must be non-empty strings, got {name!r}")
        if isinstance(value, Observer):
            out[name] = value
            continue
        if value is not None and not isinstance(value, Mapping):
            raise ConfigError(
                f"observer {name!r}: give an Observer, or a table of its kind's keys, "
                f"not a {type(value).__name__}"
            )
        keys = dict(value or {})
        kind_name = keys.pop("kind", name)
        where = f"replay observer {name!r}"
        kind = reg.get_kind("observer", kind_name, where)
        if "bandwidth" in kind.fields and "bandwidth" not in keys:
            if bandwidth is not None:
                keys["bandwidth"] = bandwidth
            elif not keys:  # its keys' defaults are no tuning of this log's choosing
                raise ConfigError(
                    f"{where}: a kind name needs a bandwidth (rad/s) to be tuned by; give "
                    "bandwidth=... or the kind's own keys"
                )
        spec = kind_spec(reg, "observer", kind_name, "kind", where)
        values = fill(where, {"kind": kind_name, **keys}, {**spec})
        ctx = BuildContext(n=model.n_joints, model=model, control_period=period, where=where)
        out[name] = kind.build(values, ctx)
    return out


def _describe(friction: Any) -> str:
    form = getattr(friction, "form", None)
    return f"{type(friction).__name__} ({form})" if form else type(friction).__name__


def _without_friction(log: RobotLog, friction: Any, tau: np.ndarray) -> np.ndarray:
    """τ − friction.torque(q̇) (module docs of `replay`), refused when q̇ is not logged."""
    if not callable(getattr(friction, "torque", None)):
        raise ConfigError(
            f"friction must have torque(dq) -> (N, n) (an ndob.identify FrictionTable), got "
            f"{type(friction).__name__}"
        )
    if log.dq is None:
        raise ConfigError(
            f"the log {log.source} has no q̇: a friction of q̇ cannot be taken out of its τ "
            "(log q̇, or replay without friction=)"
        )
    known = _series(friction.torque(np.asarray(log.dq)), tau.shape, "friction.torque(dq)")
    return np.ascontiguousarray(tau - known)


def _check_velocity(log: RobotLog, velocity: SensorStage | None) -> None:
    """Savitzky–Golay weights hold for evenly spaced samples only: refused on uneven Δt."""
    if getattr(velocity, "method", None) != "savitzky_golay" or log.n_samples < 2:
        return
    dt = log.dt
    if float(dt.max() - dt.min()) > 1e-6 * float(np.median(dt)):
        raise ConfigError(
            f"the Savitzky–Golay velocity estimator assumes evenly spaced samples, but Δt of "
            f"the log {log.source} spans {float(dt.min()):.6g} to {float(dt.max()):.6g} s; "
            "choose backward_difference, low_pass, alpha_beta or kalman (they use each Δt)"
        )


#: |τ̂| beyond this many times (1 + the largest |τ| of the log) is a diverged recursion.
DIVERGED = 1e6


def _check_bounded(
    name: str, observer: Observer, out: np.ndarray, tau: np.ndarray, time: np.ndarray, source: str
) -> None:
    """Refuse an estimate that grew without bound while staying finite (an unstable sampled
    recursion): no disturbance is a million times the largest torque the arm applied."""
    bound = DIVERGED * (1.0 + float(np.max(np.abs(tau))))
    beyond = np.flatnonzero(np.max(np.abs(out), axis=1) > bound)
    if beyond.size:
        row = int(beyond[0])
        raise ConfigError(
            f"observer {name!r} ({type(observer).__name__}) diverged on the log {source}: "
            f"|τ̂| passes {bound:.3g} N·m ({DIVERGED:g} × (1 + the largest |τ|)) at row {row} "
            f"(t = {time[row]:g} s): its sampled update is unstable at this log's Δt; lower "
            "its bandwidth or gains"
        )


def _series(value: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    arr = np.ascontiguousarray(value, dtype=float)
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ShapeError(
            f"{name} has non-finite values (first at row {np.argwhere(~np.isfinite(arr))[0][0]})"
        )
    return arr


def replay(
    log: RobotLog,
    model: Model,
    observers: Mapping[str, Any] | Sequence[str],
    *,
    bandwidth: float | None = None,
    velocity: SensorStage | None = None,
    reference: tuple[Any, Any] | None = None,
    period: float | None = None,
    friction: Any = None,
    path: str = "auto",
    registry: Any = None,
) -> ReplayResult:
    """τ̂_d of every observer over `log` (module docs).

    Args:
        log: the measured log (its joints in `model`'s order).
        model: the robot model the observers use (an observer instance keeps its own).
        observers: name → `Observer`, or name → a table of its kind's keys, or kind names.
        bandwidth: ω (rad/s) for observers given by kind name.
        velocity: the q̇ estimator when the log has no q̇ (required then; refused when the
            log has q̇, so that which q̇ was used is never a guess).
        reference: (q_d, q̇_d), each (N, n), for observers with a tracking-error coupling.
        friction: a known joint friction and sensor offset to take out of the logged τ
            before the observers read it: anything with `torque(dq) -> (N, n)` giving what
            they add to the measured τ (`ndob.identify`'s `FrictionTable`: τ_f(q̇) + o).
            τ̂ then estimates what the model and this friction still miss.
        period: the control period (s) that observers given by kind are tuned for; the
            log's nominal period (`log.period`) when it has one, required otherwise. Every
            observer still integrates with each sample's own Δt.
        path: "compiled", "interpreted", or "auto" (compiled unless a component cannot be).
    """
    if not isinstance(log, RobotLog):
        raise ConfigError(f"log must be an ndob.logs.RobotLog, got {type(log).__name__}")
    if path not in PATHS:
        raise ConfigError(f"path must be one of {', '.join(PATHS)}, got {path!r}")
    if not isinstance(model, Model):
        raise ConfigError(
            f"model must be an ndob model (ndob.contracts.Model), got {type(model).__name__}"
        )
    n, count = log.n_joints, log.n_samples
    if model.n_joints != n:
        raise ConfigError(
            f"the log {log.source} has {n} joints ({', '.join(log.joint_names)}) but the model "
            f"{model.name} has {model.n_joints}; map the log's columns to the model's joints"
        )
    if log.dq is None and velocity is None:
        raise ConfigError(
            f"the log {log.source} has no q̇: give velocity=ndob.sensing.VelocityEstimator(...)"
        )
    if log.dq is not None and velocity is not None:
        raise ConfigError(
            f"the log {log.source} has q̇ already; leave velocity out (or drop the log's q̇)"
        )
    if isinstance(observers, Mapping):
        by_kind = any(not isinstance(v, Observer) for v in observers.values())
    else:
        by_kind = isinstance(observers, Sequence) and not isinstance(observers, str)
    tuned, period_source = tuning_period(log, period, by_kind)
    built = build_observers(model, observers, bandwidth, tuned or 0.0, registry)
    _check_velocity(log, velocity)
    coupled = reference is not None
    q = np.ascontiguousarray(log.q)
    tau = np.ascontiguousarray(log.tau)
    dq = q if log.dq is None else np.ascontiguousarray(log.dq)  # not read when estimated
    if friction is not None:
        tau = _without_friction(log, friction, tau)
    if reference is not None:
        if len(reference) != 2:
            raise ConfigError("reference must be the pair (q_d, dq_d)")
        qd = _series(reference[0], (count, n), "reference q_d")
        dqd = _series(reference[1], (count, n), "reference dq_d")
    else:
        qd, dqd = q, dq
    time = np.ascontiguousarray(log.time)
    randoms = np.zeros((count, 0))
    estimates: dict[str, np.ndarray] = {}
    # Written only when q̇ is estimated (the log's own q̇ is the result's otherwise).
    dq_used = np.zeros((count, n)) if log.dq is None else dq
    paths: dict[str, str] = {}
    for name, observer in built.items():
        check = getattr(observer, "check_replay", None)
        if check is not None:  # an update that the log's own Δt and states make unstable
            check(q, np.diff(time), time)
        spec = pack_replay(model, observer, velocity, name)
        reason = spec.compiled_reason()
        how = ("compiled" if reason is None else "interpreted") if path == "auto" else path
        module = replay_module(spec, how)
        out = np.zeros((count, n))
        done = module.replay_loop(
            spec.ints, spec.floats, spec.work(), time, q, dq, tau, qd, dqd, coupled, randoms,
            out, dq_used,
        )  # fmt: skip
        if int(done) < count:
            row = int(done) - 1
            raise ConfigError(
                f"observer {name!r} ({type(observer).__name__}) diverged on the log "
                f"{log.source}: its state is not finite after row {row} (t = {time[row]:g} s); "
                "lower its bandwidth or check the log's units"
            )
        _check_bounded(name, observer, out, tau, time, log.source)
        estimates[name] = out
        paths[name] = how if reason is None else f"{how} ({reason})"
    metadata = {
        "source": log.source,
        "time_base": log.time_base,
        "observers": {k: type(v).__name__ for k, v in built.items()},
        "paths": paths,
        "tuning_period": tuned,
        "tuning_period_source": period_source,
        "bandwidth": bandwidth,
        "velocity": None if velocity is None else type(velocity).__name__,
        "friction": None if friction is None else _describe(friction),
        "reference": "given" if coupled else "none: QD, DQD = q, q̇ (coupling terms vanish)",
    }
    return ReplayResult(
        t=time,
        tau=tau,
        tau_hat=estimates,
        dq=dq_used if log.dq is None else log.dq,
        joint_names=log.joint_names,
        joint_kinds=tuple(getattr(k, "value", k) for k in model.joint_kinds),
        metadata=metadata,
    )
