"""The search for an excitation: `run_design`, and its result `ExcitationResult`.

The maths (criterion, constraints, the smooth continuation and its gradient) is in
`ndob.identify.excite.design`; this module draws the starts, runs the stages and measures the
result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.identify.excite.design import PEAK_GRID, SCHEDULE, Problem, basis, coefficients
from ndob.identify.excite.limits import Limits
from ndob.identify.excite.regressor import (
    BASE_STATES,
    BASE_TOLERANCE,
    Regressor,
    base_columns,
    random_states,
)
from ndob.identify.threads import single_blas_thread
from ndob.references import Fourier


@dataclass(frozen=True)
class ExcitationResult:
    """A designed excitation: the reference, its criterion and how close it runs to the limits.

    - `reference`: the `Fourier` reference (one period is `period` s);
    - `condition_number`: cond(W) of the design; `initial_condition_number`: that of the
      first restart's random feasible start (scaled onto the limits like every candidate);
      `restart_conditions`: (start, end, iterations) per restart;
    - `start_posture`: q(0), where the robot must be (at rest) when the reference starts;
    - `peaks`: per joint, `position_min`, `position_max`, `velocity`, `acceleration`
      (max |q̇|, max |q̈|) and `excursion` (max |q − q₀|), on a grid of 64 N points per
      period; `limits`: the `Limits` used;
    - `base_columns`: the regressor columns the criterion used (names);
    - `settings`: the design's inputs, every default included; `seconds`: its wall time;
      `joint_names`: the robot's, in the reference's order.
    """

    reference: Fourier
    condition_number: float
    initial_condition_number: float
    restart_conditions: tuple[tuple[float, float, int], ...]
    start_posture: tuple[float, ...]
    peaks: dict[str, tuple[float, ...]]
    limits: Limits
    base_columns: tuple[str, ...]
    settings: dict[str, Any]
    seconds: float
    joint_names: tuple[str, ...]

    @property
    def period(self) -> float:
        return self.reference.period


def _problem(model: Any, limits: Limits, offset: FloatArray, settings: dict[str, Any]) -> Problem:
    from ndob.identify.excite.regressor import pinocchio_of

    harmonics = settings["harmonics"]
    reg = Regressor(pinocchio_of(model), settings["joint_terms"])
    count = max(BASE_STATES, 4 * reg.n_columns // reg.n_joints)
    states = random_states(
        limits.usable_lower,
        limits.usable_upper,
        limits.usable_velocity,
        limits.usable_acceleration,
        count,
        settings["seed"],
    )
    columns = base_columns(reg.stacked(*states), BASE_TOLERANCE)
    omega = 2.0 * math.pi * settings["base_frequency"]
    period = 1.0 / settings["base_frequency"]
    k = settings["samples_per_period"]
    kf = PEAK_GRID * harmonics
    return Problem(
        regressor=reg,
        columns=columns,
        limits=limits,
        offset=offset,
        harmonics=harmonics,
        grid=basis(
            harmonics, omega, (np.arange(k) + 0.5) * period / k
        ),  # t = 0 is at rest: sgn(q̇) undefined
        fine=basis(harmonics, omega, np.arange(kf) * period / kf),
        bernstein=math.pi**2 * harmonics**2 / (2.0 * kf**2),
    )


def run_design(
    model: Any, limits: Limits, offset: FloatArray, settings: dict[str, Any]
) -> ExcitationResult:
    """The search of the module docs for checked inputs (`design_excitation` checks them)."""
    with single_blas_thread():
        return _run_design(model, limits, offset, settings)


def _run_design(
    model: Any, limits: Limits, offset: FloatArray, settings: dict[str, Any]
) -> ExcitationResult:
    start = time.perf_counter()
    problem = _problem(model, limits, offset, settings)
    n, width = model.n_joints, 2 * (settings["harmonics"] - 1)
    rng = np.random.default_rng(settings["seed"])
    best: tuple[float, FloatArray] | None = None
    history = []
    for _ in range(settings["restarts"]):
        x = rng.standard_normal(n * width)
        start_condition = problem.condition(x.reshape(n, width))
        iterations = 0
        for power, softness in SCHEDULE:
            found = minimize(
                problem.objective,
                x,
                args=(power, softness),
                jac=True,
                method="L-BFGS-B",
                options={"maxiter": settings["max_iterations"]},
            )
            x, iterations = np.asarray(found.x), iterations + int(found.nit)
        end_condition = problem.condition(x.reshape(n, width))
        history.append((start_condition, end_condition, iterations))
        if best is None or end_condition < best[0]:
            best = (end_condition, x)
    assert best is not None
    x = best[1].reshape(n, width)
    z = problem.exact_scales(x)[:, None] * x
    if not math.isfinite(best[0]) or not np.all(np.isfinite(z)):
        raise ConfigError(
            "no excitation with these settings sees every base parameter; raise harmonics "
            "or samples_per_period"
        )
    a, b = coefficients(settings["harmonics"], z)
    reference = Fourier.create(settings["base_frequency"], a, b, offset)
    q, dq, ddq = problem.trajectory(z, problem.fine)
    names = problem.regressor.columns
    peaks = {
        "position_min": tuple(q.min(axis=0)),
        "position_max": tuple(q.max(axis=0)),
        "excursion": tuple(np.abs(q - offset).max(axis=0)),
        "velocity": tuple(np.abs(dq).max(axis=0)),
        "acceleration": tuple(np.abs(ddq).max(axis=0)),
    }
    return ExcitationResult(
        reference=reference,
        condition_number=best[0],
        initial_condition_number=history[0][0],
        restart_conditions=tuple(history),
        start_posture=tuple(float(v) for v in reference.evaluate(0.0).position),
        peaks={k: tuple(float(v) for v in vals) for k, vals in peaks.items()},
        limits=limits,
        base_columns=tuple(names[c] for c in problem.columns),
        settings=dict(settings),
        seconds=time.perf_counter() - start,
        joint_names=tuple(model.joint_names),
    )
