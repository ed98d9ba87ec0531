"""Pack one observer (its model, and a velocity estimator) for the replay skeleton.

The arrays follow `ndob.engine.layout` (a header, one descriptor per slot, then the
components' own numbers) so that the composer's slot functions read them as they read a
closed loop's; the header keeps only the counts the replay reads (n, the observer's and the
stage's states, the workspace). Slots: the observer's model, the observer, then the
velocity estimator when the log has no q̇.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ndob.contracts import Model, Observer, SensorStage
from ndob.engine import layout as L
from ndob.engine.spec import Slot, _Arrays, compiled_reason
from ndob.errors import ConfigError
from ndob.models.base import as_model


@dataclass(frozen=True)
class ReplayStructure:
    """What the replay module's code depends on: the slots' kinds and the state sizes."""

    n: int
    kinds: tuple[Any, ...]
    obs_needs: frozenset[str]
    nxo: int
    nxs: int

    def key(self) -> tuple[Any, ...]:
        return (self.n, self.nxo, self.nxs, self.kinds, tuple(sorted(self.obs_needs)))


@dataclass(frozen=True, eq=False)
class ReplaySpec:
    """One observer as arrays, with its structure (see module docs)."""

    structure: ReplayStructure
    slots: tuple[Slot, ...]
    ints: np.ndarray
    floats: np.ndarray
    workspace: int

    def compiled_reason(self) -> str | None:
        return compiled_reason(self.slots)

    def work(self) -> np.ndarray:
        """A zeroed workspace of the right size (at least one float)."""
        return np.zeros(max(1, self.workspace))


def observer_model(model: Model, observer: Observer, name: str) -> Model:
    """The model whose evaluations the observer reads: its own, else `model`; the joint
    counts must agree."""
    if not isinstance(observer, Observer):
        raise ConfigError(
            f"observer {name!r} is a {type(observer).__name__}, not an ndob.contracts.Observer; "
            "give an Observer instance or a registered observer kind name"
        )
    own = observer.observer_model
    chosen = as_model(own if own is not None else model, f"observer {name!r}'s model")
    if observer.n_joints != chosen.n_joints:
        raise ConfigError(
            f"observer {name!r} has {observer.n_joints} joints but its model has {chosen.n_joints}"
        )
    return chosen


def pack_replay(
    model: Model, observer: Observer, velocity: SensorStage | None = None, name: str = "observer"
) -> ReplaySpec:
    """The `ReplaySpec` of `observer` on `model` (with `velocity` estimating q̇)."""
    chosen = observer_model(model, observer, name)
    n = chosen.n_joints
    slots = [
        Slot("obs_model", chosen, chosen.pack()),
        Slot("observer", observer, observer.pack()),
    ]
    if velocity is not None:
        if not isinstance(velocity, SensorStage):
            raise ConfigError(
                f"velocity must be an ndob.sensing.VelocityEstimator, got {type(velocity).__name__}"
            )
        slots.append(Slot("sensor", velocity, velocity.pack(n)))
    arrays = _Arrays(len(slots))
    for index, slot in enumerate(slots):
        # Each state lives in its own array (the observer's XO, the stage's XS): offset 0.
        arrays.add(index, slot.packed, 0, 0)
    arrays.ints[L.H_N] = n
    arrays.ints[L.H_NXO] = slots[1].packed.state
    arrays.ints[L.H_NXS] = slots[2].packed.state if velocity is not None else 0
    arrays.ints[L.H_NWS] = arrays.workspace
    structure = ReplayStructure(
        n=n,
        kinds=tuple(s.kind for s in slots),
        obs_needs=observer.needs,
        nxo=slots[1].packed.state,
        nxs=slots[2].packed.state if velocity is not None else 0,
    )
    return ReplaySpec(
        structure=structure,
        slots=tuple(slots),
        ints=np.array(arrays.ints, dtype=np.int64),
        floats=np.array(arrays.floats if arrays.floats else [0.0], dtype=float),
        workspace=arrays.workspace,
    )
