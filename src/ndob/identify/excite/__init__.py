"""Excitation design for identification: `design_excitation` and `ndob excite`.

```python
from ndob.identify.excite import design_excitation
from ndob.models import load

panda = load("panda")
result = design_excitation(
    panda, harmonics=5, base_frequency=0.1, acceleration_limits=[10, 5, 10, 10, 10, 10, 10],
    margin=0.1, offset="middle", seed=1,
)
result.reference            # a `fourier` reference: run it in a scenario or on the robot
result.condition_number     # cond of the base regressor over one period
result.start_posture        # q(0): bring the robot there, at rest, before it starts
```

The maths and choices are in `ndob.identify.excite.design` and `docs/excitation_and_payload.md`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ndob.errors import ConfigError
from ndob.identify.excite.design import METHOD
from ndob.identify.excite.limits import Limits, joint_limits
from ndob.identify.excite.regressor import BASE_TOLERANCE, JOINT_TERMS, check_terms
from ndob.identify.excite.search import ExcitationResult, run_design

__all__ = [
    "DEFAULTS",
    "JOINT_TERMS",
    "ExcitationResult",
    "Limits",
    "design_excitation",
    "joint_limits",
]

#: The settings a design may leave out, and what they are then (every one in the report).
DEFAULTS: dict[str, Any] = {
    "samples_per_period": 60,
    "restarts": 4,
    "max_iterations": 200,
    "joint_terms": JOINT_TERMS,
}
#: Bounds that keep one design within seconds to minutes on a laptop.
BOUNDS = {
    "harmonics": (2, 20),
    "samples_per_period": (8, 2000),
    "restarts": (1, 100),
    "max_iterations": (1, 10000),
    "seed": (0, 2**63 - 1),
}


def _integer(value: object, key: str) -> int:
    low, high = BOUNDS[key]
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ConfigError(f"'{key}' must be a whole number, got {value!r:.80}")
    if not low <= int(value) <= high:
        raise ConfigError(f"'{key}' must be between {low} and {high}, got {value!r}")
    return int(value)


def _offset(offset: ArrayLike | str, limits: Limits) -> tuple[np.ndarray, str]:
    from ndob.identify.excite.limits import _vector

    n = limits.lower.size
    if isinstance(offset, str):
        if offset != "middle":
            raise ConfigError(
                f"'offset' must be 'middle' (of the position limits) or one angle per joint, "
                f"got {offset!r:.80}"
            )
        return (limits.lower + limits.upper) / 2.0, "the middle of the position limits"
    q0 = _vector(offset, n, "offset")
    outside = np.flatnonzero(~((q0 > limits.usable_lower) & (q0 < limits.usable_upper)))
    if outside.size:
        j = int(outside[0])
        raise ConfigError(
            f"'offset' of joint {j + 1} ({q0[j]:g}) is not inside the usable position range "
            f"({limits.usable_lower[j]:g}, {limits.usable_upper[j]:g}) (limits less the margin)"
        )
    return q0, "given"


def design_excitation(
    model: Any,
    *,
    harmonics: int,
    base_frequency: float,
    acceleration_limits: ArrayLike,
    margin: float,
    offset: ArrayLike | str,
    seed: int,
    position_limits: tuple[ArrayLike, ArrayLike] | None = None,
    velocity_limits: ArrayLike | None = None,
    samples_per_period: int = DEFAULTS["samples_per_period"],
    restarts: int = DEFAULTS["restarts"],
    max_iterations: int = DEFAULTS["max_iterations"],
    joint_terms: Sequence[str] = DEFAULTS["joint_terms"],
) -> ExcitationResult:
    """The Fourier excitation of `model` (a `PinocchioModel`) minimising cond of its base
    regressor within the limits, at rest at t = 0 (`ndob.identify.excite.design`).

    - `harmonics` N ≥ 2 and `base_frequency` (Hz): the series; one period is 1/f s.
    - `acceleration_limits` (rad/s², per joint or one for all): required; position and
      velocity limits are the robot file's unless given (`position_limits = (lower,
      upper)`); `margin` in [0, 1) keeps that fraction of each limit free.
    - `offset`: q₀, the centre of the motion, per joint, or "middle" (of the position
      limits); the start posture q(0) = q₀ − Σ_l b_l/(l ω_f) is in the result.
    - `seed`, `restarts`, `max_iterations`: the search (same seed, same design).
    - `samples_per_period`: the instants of the criterion (≥ 4 N).
    - `joint_terms`: per-joint columns identified with the links (`regressor.JOINT_TERMS`).
    """
    harmonics = _integer(harmonics, "harmonics")
    if isinstance(base_frequency, bool) or not isinstance(base_frequency, int | float):
        raise ConfigError(f"'base_frequency' must be a number (Hz), got {base_frequency!r:.80}")
    if not 0.0 < float(base_frequency) < 1e3:
        raise ConfigError(f"'base_frequency' must be in (0, 1000) Hz, got {base_frequency!r}")
    samples = _integer(samples_per_period, "samples_per_period")
    if samples < 4 * harmonics:
        raise ConfigError(
            f"'samples_per_period' ({samples}) must be at least 4 × harmonics ({4 * harmonics})"
        )
    settings = {
        "harmonics": harmonics,
        "base_frequency": float(base_frequency),
        "samples_per_period": samples,
        "seed": _integer(seed, "seed"),
        "restarts": _integer(restarts, "restarts"),
        "max_iterations": _integer(max_iterations, "max_iterations"),
        "joint_terms": check_terms(joint_terms),
        "base_tolerance": BASE_TOLERANCE,
        "method": METHOD,
    }
    limits = joint_limits(model, acceleration_limits, margin, position_limits, velocity_limits)
    q0, origin = _offset(offset, limits)
    settings["offset"] = origin
    return run_design(model, limits, q0, settings)
