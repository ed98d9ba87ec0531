"""The observer families `ndob tune` tunes: how each is built from one bandwidth ω (the
classes' own `from_bandwidth`, docs/observers.md) and the scenario keys that build the same
observer from a file.

The super-twisting observer is not among them: with L = 0 it is `momentum2`, and its sliding
terms are nonlinear (no spectral radius; docs/tuning.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ndob.errors import ConfigError
from ndob.observers import (
    AccelerationObserver,
    ExtendedStateObserver,
    KalmanDisturbanceObserver,
    LinearDOB,
    MomentumObserver,
    PaperObserver,
    SecondOrderMomentumObserver,
    TimeDelayEstimator,
)
from ndob.observers.bandwidth import largest_inertia


@dataclass(frozen=True)
class Family:
    """`kind` (the scenario name), `label`, `build(setup, ω)` and `keys(setup, ω)`: the
    keys of a `[cases.NAME]` table that build the same observer."""

    kind: str
    label: str
    build: Callable[[Any, float], Any]
    keys: Callable[[Any, float], dict[str, Any]]
    gains: Callable[[Any, float], str]


def _q0(setup: Any) -> list[float]:
    return [float(v) for v in setup.q0]


def _paper_alpha(setup: Any, w: float) -> float:
    return w * largest_inertia(setup.model, setup.q0)


FAMILIES: tuple[Family, ...] = (
    Family(
        "paper",
        "paper, eqs. (11)–(14), implicit",
        lambda s, w: PaperObserver(
            s.model,
            _paper_alpha(s, w),
            s.gamma,
            discretization="implicit",
            sample_time=s.control_period,
        ),
        lambda s, w: {
            "alpha": _paper_alpha(s, w),
            "gamma": s.gamma,
            "discretization": "implicit",
        },
        lambda s, w: f"α = {_paper_alpha(s, w):.4g}, γ = {s.gamma:g}",
    ),
    Family(
        "acceleration",
        "eq. (2), acceleration-based",
        lambda s, w: AccelerationObserver.from_bandwidth(s.model, w),
        lambda s, w: {"bandwidth": w},
        lambda s, w: f"L = {w:.4g} I",
    ),
    Family(
        "momentum",
        "generalized momentum, first order",
        lambda s, w: MomentumObserver.from_bandwidth(s.model, w),
        lambda s, w: {"bandwidth": w},
        lambda s, w: f"K_O = {w:.4g} I",
    ),
    Family(
        "momentum2",
        "generalized momentum, second order",
        lambda s, w: SecondOrderMomentumObserver.from_bandwidth(s.model, w),
        lambda s, w: {"bandwidth": w},
        lambda s, w: f"K₁ = {2 * w:.4g}, K₂ = {w * w:.4g}",
    ),
    Family(
        "eso",
        "extended-state observer (current)",
        lambda s, w: ExtendedStateObserver.from_bandwidth(s.model, w),
        lambda s, w: {"bandwidth": w},
        lambda s, w: f"β = ({3 * w:.4g}, {3 * w * w:.4g}, {w**3:.4g})",
    ),
    Family(
        "kalman",
        "Kalman filter, momentum + random walk",
        lambda s, w: KalmanDisturbanceObserver.from_bandwidth(
            s.model, w, sample_time=s.control_period, measurement=1.0
        ),
        # r only scales P (the estimate does not depend on it); written out so that the
        # scenario builds the same numbers
        lambda s, w: {"bandwidth": w, "measurement": 1.0},
        lambda s, w: f"q_d/r = {_kalman_ratio(w, s.control_period):.4g}",
    ),
    Family(
        "linear_dob",
        "linear DOB, Q-filter (exact)",
        lambda s, w: LinearDOB.from_bandwidth(s.model, w, q_nominal=s.q0),
        lambda s, w: {"bandwidth": w, "q_nominal": _q0(s)},
        lambda s, w: f"Q cut-off {w:.4g} rad/s, J_n = diag M(q₀)",
    ),
    Family(
        "tde",
        "time-delay estimation, low-passed",
        lambda s, w: TimeDelayEstimator.from_bandwidth(s.model, w, q_nominal=s.q0),
        lambda s, w: {"bandwidth": w, "q_nominal": _q0(s)},
        lambda s, w: f"cut-off {w:.4g} rad/s, M̄ = diag M(q₀)",
    ),
)


def _kalman_ratio(w: float, period: float) -> float:
    from ndob.observers.kalman import matched_ratio

    return matched_ratio(w, period)


def family(kind: str) -> Family:
    """The family of scenario kind `kind`, or a `ConfigError` listing them."""
    for item in FAMILIES:
        if item.kind == kind:
            return item
    names = ", ".join(f.kind for f in FAMILIES)
    raise ConfigError(f"unknown observer family {kind!r} for tuning; known: {names}")
