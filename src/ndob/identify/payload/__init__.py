"""Payload identification: the 10 inertial parameters of a load at the tool, from logs.

Two ways, both linear in the load's parameters π (`ndob.identify.payload.regressor`):

- `identify_payload(model, log, ...)`: a log of the loaded robot and the unloaded model.
  The residual τ − (M q̈ + C q̇ + G)_unloaded (+ the unloaded robot's known friction τ_d,
  when given) is τ_load = J_Fᵀ Y(v_F, a_F) π, plus any per-joint `nuisance` terms fitted
  alongside (viscous, Coulomb, offset) when the friction is not known.
- `identify_payload_difference(model, loaded, unloaded, ...)`: the same motion logged with
  and without the load. The unloaded log's residual is subtracted sample by sample, so what
  the model gets wrong with or without the load (friction, link parameters, sensor offsets)
  cancels, up to how much the two motions differ.

Both filter q̇ and τ alike (`ndob.identify.payload.signals`), fit by weighted least squares with
standard errors, refuse a log that cannot see some parameters (naming them), and keep the
estimate physically consistent (pseudo-inertia ⪰ 0, mass bounds; `ndob.identify.payload.fit`).
The result applies to the model with `apply_payload(model, estimate)`, a new
`PinocchioModel` that every path of ndob runs; `estimate.point_mass()` gives the
(mass, offset) that `ndob.models.with_payload` takes, for a load whose rotational inertia
does not matter.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ndob.errors import ConfigError, ModelError, ShapeError
from ndob.identify.payload.estimate import PayloadEstimate, apply_payload
from ndob.identify.payload.fit import NotIdentifiable, fit_load
from ndob.identify.payload.regressor import (
    NUISANCE,
    PARAMETERS,
    known_torque,
    load_regressor,
    nuisance_columns,
)
from ndob.identify.payload.signals import prepare
from ndob.identify.signals import Signals

__all__ = [
    "PARAMETERS",
    "NotIdentifiable",
    "PayloadEstimate",
    "apply_payload",
    "identify_payload",
    "identify_payload_difference",
]


def _frame(model: Any, tool_frame: str | None) -> tuple[int, str]:
    from ndob.models.pinocchio_model import PinocchioModel

    if not isinstance(model, PinocchioModel):
        raise ModelError(
            f"payload identification needs a robot loaded through Pinocchio, got "
            f"{type(model).__name__}"
        )
    name = model.tool_frame if tool_frame is None else tool_frame
    fid = model.frame_id(name)
    if model.pin_model.frames[fid].parentJoint == 0:
        raise ModelError(f"frame {name!r} is fixed to the base; no joint carries a load there")
    return fid, name


def _check_log(model: Any, log: Any, what: str) -> None:
    from ndob.logs import RobotLog

    if not isinstance(log, RobotLog):
        raise ConfigError(f"{what} must be a RobotLog, got {type(log).__name__}")
    if log.n_joints != model.n_joints:
        raise ShapeError(
            f"{what} has {log.n_joints} joints but the model {model.name!r} has {model.n_joints}"
        )


def _nuisance(terms: Sequence[str]) -> tuple[str, ...]:
    if isinstance(terms, str) or not all(isinstance(t, str) for t in terms):
        raise ConfigError(f"nuisance must be a list of names from {', '.join(NUISANCE)}")
    bad = [t for t in terms if t not in NUISANCE]
    if bad or len(set(terms)) != len(terms):
        raise ConfigError(
            f"nuisance must name distinct terms from {', '.join(NUISANCE)}, got {list(terms)}"
        )
    return tuple(t for t in NUISANCE if t in terms)


def _bounds(mass_bounds: tuple[float, float]) -> tuple[float, float]:
    try:
        low, high = (float(v) for v in mass_bounds)
    except (TypeError, ValueError):
        raise ConfigError(
            f"mass_bounds must be (low, high) in kg, got {mass_bounds!r:.80}"
        ) from None
    if not (0.0 <= low < high) or math.isnan(high):
        raise ConfigError(f"mass_bounds must satisfy 0 ≤ low < high, got {mass_bounds!r}")
    return low, high


def _residual(model: Any, sig: Signals, fid: int, friction: Any) -> tuple[np.ndarray, np.ndarray]:
    """(Y_load (K n, 10), τ − rigid + known τ_d flattened (K n,))."""
    rows, rigid = load_regressor(model, fid, sig.q, sig.dq, sig.ddq)
    known = known_torque(friction, model, sig.time, sig.q, sig.dq)
    return rows, (sig.tau - rigid + known).ravel()


def _estimate(
    model: Any,
    sig: Signals,
    rows: np.ndarray,
    residual: np.ndarray,
    terms: tuple[str, ...],
    frame: str,
    method: str,
    mass_bounds: tuple[float, float],
) -> PayloadEstimate:
    cols, extra = nuisance_columns(terms, sig.dq)
    a = np.hstack([rows, cols])
    fit = fit_load(a, residual, model.n_joints, [*PARAMETERS, *extra], mass_bounds)
    return PayloadEstimate(
        parameters=tuple(float(v) for v in fit.parameters[:10]),
        standard_errors=tuple(float(v) for v in fit.standard_errors[:10]),
        least_squares=tuple(float(v) for v in fit.least_squares[:10]),
        frame=frame,
        method=method,
        nuisance={k: float(v) for k, v in zip(extra, fit.parameters[10:], strict=True)},
        residual_rms=tuple(float(v) for v in fit.residual_rms),
        condition_number=fit.condition_number,
        constrained=fit.constrained,
        min_pseudo_inertia_eigenvalue=fit.min_pseudo_inertia_eigenvalue,
        filter_cutoff=sig.info["cutoff"],
        samples=int(sig.time.size),
    )


def identify_payload(
    model: Any,
    log: Any,
    *,
    filter_cutoff: float | None,
    friction: Any,
    nuisance: Sequence[str],
    tool_frame: str | None = None,
    mass_bounds: tuple[float, float] = (0.0, math.inf),
) -> PayloadEstimate:
    """The load at `tool_frame` (default: the model's tool frame) from a loaded `log` and
    the unloaded `model` (module docs).

    - `filter_cutoff`: Hz of the zero-phase low-pass on q̇ and τ, or None for none;
    - `friction`: the unloaded robot's memoryless friction term (e.g. a `StribeckFriction`
      identified without the load), or None when it is not known;
    - `nuisance`: per-joint terms fitted beside the load ("viscous", "coulomb", "offset");
    - `mass_bounds`: (low, high) kg imposed with the pseudo-inertia condition.
    """
    fid, frame = _frame(model, tool_frame)
    _check_log(model, log, "log")
    terms, bounds = _nuisance(nuisance), _bounds(mass_bounds)
    sig = prepare(log, filter_cutoff)
    rows, residual = _residual(model, sig, fid, friction)
    return _estimate(model, sig, rows, residual, terms, frame, "model", bounds)


def identify_payload_difference(
    model: Any,
    loaded: Any,
    unloaded: Any,
    *,
    filter_cutoff: float | None,
    nuisance: Sequence[str],
    tool_frame: str | None = None,
    mass_bounds: tuple[float, float] = (0.0, math.inf),
) -> PayloadEstimate:
    """The load from a `loaded` and an `unloaded` log of the same motion, sampled at the
    same instants (module docs); arguments as `identify_payload`."""
    fid, frame = _frame(model, tool_frame)
    _check_log(model, loaded, "the loaded log")
    _check_log(model, unloaded, "the unloaded log")
    t_l, t_u = np.asarray(loaded.time), np.asarray(unloaded.time)
    period = float(np.median(np.diff(t_l)))
    if t_l.shape != t_u.shape or np.max(np.abs((t_l - t_l[0]) - (t_u - t_u[0]))) > 0.01 * period:
        raise ConfigError(
            f"the loaded ({t_l.size} samples) and unloaded ({t_u.size} samples) logs must be the "
            "same motion sampled at the same instants (same length, same times from their "
            "start within 1 % of a period)"
        )
    terms, bounds = _nuisance(nuisance), _bounds(mass_bounds)
    sig_l, sig_u = prepare(loaded, filter_cutoff), prepare(unloaded, filter_cutoff)
    rows, residual_l = _residual(model, sig_l, fid, None)
    _, residual_u = _residual(model, sig_u, fid, None)
    return _estimate(
        model, sig_l, rows, residual_l - residual_u, terms, frame, "difference", bounds
    )
