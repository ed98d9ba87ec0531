"""Settings of the sampled-data loop: rates, sensor noise, saturation, divergence bound."""

from __future__ import annotations

from dataclasses import dataclass

from ndob._validate import require_positive
from ndob.errors import ConfigError


@dataclass(frozen=True)
class SensorNoise:
    """Zero-mean Gaussian noise on measured q and q̇ (standard deviations, SI units).

    Scalars apply to every joint. `seed` feeds `numpy.random.default_rng`; no global RNG.
    """

    position_std: float | tuple[float, ...] = 0.0
    velocity_std: float | tuple[float, ...] = 0.0
    seed: int = 0

    @property
    def enabled(self) -> bool:
        def nonzero(v: float | tuple[float, ...]) -> bool:
            return any(x != 0 for x in v) if isinstance(v, tuple) else v != 0

        return nonzero(self.position_std) or nonzero(self.velocity_std)


@dataclass(frozen=True)
class SimulationSettings:
    """How the closed loop is run.

    - `duration`: simulated time, s.
    - `control_period`: T, s; controller and observer run at t_k = kT with zero-order hold.
    - `noise`: sensor noise on what the controller measures.
    - `torque_limit`: optional symmetric saturation of the commanded torque (per joint).
    - `state_bound`: a run whose |q| or |q̇| exceeds it, or turns non-finite, has diverged.
    """

    duration: float = 20.0
    control_period: float = 1e-3
    noise: SensorNoise = SensorNoise()
    torque_limit: float | tuple[float, ...] | None = None
    state_bound: float = 1e4

    def __post_init__(self) -> None:
        require_positive(self.duration, "duration")
        require_positive(self.control_period, "control_period")
        require_positive(self.state_bound, "state_bound")
        if self.control_period > self.duration:
            raise ConfigError("control_period must not exceed duration")

    @property
    def n_samples(self) -> int:
        """Number of control periods N; the loop records N + 1 instants."""
        return int(round(self.duration / self.control_period))
