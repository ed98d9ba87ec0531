"""The observer contract: explicit state in, explicit state out.

    state0 = observer.initial_state(sample)
    τ̂_d   = observer.estimate(state, sample)
    ẋ      = observer.derivative(state, sample, torque)

`derivative` is the observer's continuous-time dynamics. The sampled-data loop discretises
it with forward Euler at the control period T, x_{k+1} = x_k + T ẋ(x_k, sample_k, τ_k)
(see `ndob.controllers.DisturbanceCompensated.update`), and the continuous-time reference
mode integrates it exactly together with the plant.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from ndob._validate import FloatArray
from ndob.sample import Sample


@runtime_checkable
class Observer(Protocol):
    @property
    def n_joints(self) -> int: ...

    def initial_state(self, sample: Sample) -> FloatArray: ...

    def estimate(self, state: FloatArray, sample: Sample) -> FloatArray: ...

    def derivative(self, state: FloatArray, sample: Sample, torque: FloatArray) -> FloatArray: ...
