"""What the digital controller sees at one control instant."""

from __future__ import annotations

from dataclasses import dataclass

from ndob._validate import FloatArray


@dataclass(frozen=True, slots=True)
class Sample:
    """One control-instant measurement and reference (all (n,) arrays, SI units).

    `q`, `dq` are the *measured* joint positions and velocities (with sensor noise when it is
    on); `ddq` is the acceleration estimate available to an observer that needs one (eq. 2):
    the backward difference of measured velocities in the sampled-data loop, or the true
    acceleration in the continuous-time reference mode. `q_d`, `dq_d`, `ddq_d` are the
    reference. The errors follow the paper: Δq = q_d − q and Δq̇ = q̇_d − q̇.
    """

    t: float
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    q_d: FloatArray
    dq_d: FloatArray
    ddq_d: FloatArray

    @property
    def position_error(self) -> FloatArray:
        """Δq = q_d − q."""
        return self.q_d - self.q

    @property
    def velocity_error(self) -> FloatArray:
        """Δq̇ = q̇_d − q̇."""
        return self.dq_d - self.dq
