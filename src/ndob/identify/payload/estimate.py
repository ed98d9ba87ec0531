"""`PayloadEstimate`: an identified load, and the loaded model it makes.

π = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) in the tool frame F: c
the centre of mass, I the rotational inertia about F's origin, both in F's axes
(Pinocchio's `Inertia.FromDynamicParameters`). The inertia about the centre of mass is
I_c = I − m S(c)ᵀ S(c) (parallel axes; S(c) the cross-product matrix).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ndob._validate import FloatArray
from ndob.errors import ModelError


@dataclass(frozen=True)
class PayloadEstimate:
    """An identified load at `frame` (module docs).

    - `parameters`: π, physically consistent (pseudo-inertia ⪰ 0, within the mass bounds);
      `least_squares`: the weighted least-squares π before the constraints; `constrained`:
      whether they changed it; `standard_errors`: of the least-squares π (`ndob.identify.payload.fit`);
    - `nuisance`: fitted per-joint terms by name; `residual_rms`: per joint, N·m;
    - `condition_number`: of the weighted regressor with unit columns;
    - `method`: "model" (one log and the unloaded model) or "difference" (two logs);
    - `filter_cutoff` (Hz, or None) and `samples`: what the fit read.
    """

    parameters: tuple[float, ...]
    standard_errors: tuple[float, ...]
    least_squares: tuple[float, ...]
    frame: str
    method: str
    nuisance: dict[str, float]
    residual_rms: tuple[float, ...]
    condition_number: float
    constrained: bool
    min_pseudo_inertia_eigenvalue: float
    filter_cutoff: float | None
    samples: int

    @property
    def mass(self) -> float:
        """m, kg."""
        return self.parameters[0]

    @property
    def com(self) -> FloatArray:
        """c, the centre of mass in the tool frame, m (NaN for a massless estimate)."""
        m = self.parameters[0]
        return np.array(self.parameters[1:4]) / m if m > 0 else np.full(3, np.nan)

    @property
    def inertia(self) -> FloatArray:
        """I about the tool frame's origin, in its axes (3, 3), kg·m²."""
        ixx, ixy, iyy, ixz, iyz, izz = self.parameters[4:10]
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    @property
    def inertia_com(self) -> FloatArray:
        """I_c about the centre of mass, in the tool frame's axes (3, 3), kg·m²."""
        c = self.com
        if not np.all(np.isfinite(c)):
            return self.inertia
        return self.inertia - self.mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))

    def spatial_inertia(self) -> pin.Inertia:
        """The load as a `pinocchio.Inertia` in the tool frame."""
        return pin.Inertia.FromDynamicParameters(np.array(self.parameters))

    def point_mass(self) -> tuple[float, FloatArray]:
        """(mass, centre of mass in the tool frame): the arguments of
        `ndob.models.with_payload`, which adds a point mass (no rotational inertia)."""
        return self.mass, self.com


def apply_payload(model: object, estimate: PayloadEstimate) -> object:
    """A new `PinocchioModel`: `model` with the load rigidly added to the body that carries
    `estimate.frame` (its full spatial inertia, not only a point mass)."""
    from ndob.models.pinocchio_model import PinocchioModel

    if not isinstance(model, PinocchioModel):
        raise ModelError(
            f"apply_payload needs a PinocchioModel, got {type(model).__name__}; for the "
            "closed-form models use ndob.models.with_payload(model, *estimate.point_mass())"
        )
    pm = copy.deepcopy(model.pin_model)
    frame = pm.frames[model.frame_id(estimate.frame)]
    if frame.parentJoint == 0:
        raise ModelError(f"frame {estimate.frame!r} is fixed to the base; nothing carries it")
    pm.inertias[frame.parentJoint] = pm.inertias[frame.parentJoint] + frame.placement.act(
        estimate.spatial_inertia()
    )
    return PinocchioModel(pm, tool_frame=model.tool_frame, name=f"{model.name}+payload")
