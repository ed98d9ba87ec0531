"""The 4-DOF SCARA of the paper, eqs. (16) and (17), in closed form.

Axis conventions (NOTES.md §4; consistent with the signs of (16) and (17)):

- the base frame has z pointing **up**; joints 1 and 2 rotate about +z;
- joint 3 is prismatic and q3 is positive **downward**: the tool height is z = −q3;
- joint 4 rotates about the downward axis, so the tool's yaw is φ = q1 + q2 − q4;
- links 3 and 4 are point masses at the tip of link 2 with rotational inertias I3, I4.

The dynamic parameters p1..p5 follow from the physical constants of NOTES.md §4 (taken there
from a public reimplementation of the journal version of this work):

    p1 = I1+I2+I3+I4 + m1 x1² + m2 (x2² + a1²) + (m3+m4)(a1² + a2²)
    p2 = 2 a1 (m2 x2 + a2 (m3+m4))
    p3 = I2+I3+I4 + m2 x2² + a2² (m3+m4)
    p4 = m3 + m4
    p5 = I4

The Coriolis matrix is the Christoffel one (NOTES.md §3), h = −½ p2 sin q2:

    C11 = h q̇2, C12 = h (q̇1 + q̇2), C21 = −h q̇1, all others 0.

The matrix printed in (16) gives the same C q̇ but Ṁ − 2C is not skew-symmetric with it; it is
available as `coriolis_form="printed"`.

The maths is in `ndob.models.scara_kernels`; this class holds the constants.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from ndob._validate import as_vector, real, require_positive
from ndob.contracts import Model, ModelKernels, Packed
from ndob.errors import ConfigError, ModelError
from ndob.models import scara_kernels as _k
from ndob.models.base import JointKind


@dataclass(frozen=True)
class ScaraConstants:
    """Physical constants of the SCARA (NOTES.md §4). Masses kg, lengths m, inertias kg·m²."""

    m1: float = 15.0
    m2: float = 12.0
    m3: float = 3.0
    m4: float = 3.0
    a1: float = 0.5
    a2: float = 0.4
    x1: float = 0.25
    x2: float = 0.2
    I1: float = 0.02087 * 15.0
    I2: float = 0.08 * 12.0
    I3: float = 0.05
    I4: float = 0.02 * 3.0
    g: float = 9.8

    def __post_init__(self) -> None:
        try:
            for name in ("m1", "m2", "m3", "m4", "a1", "a2", "I1", "I2", "I3", "I4"):
                require_positive(getattr(self, name), f"ScaraConstants.{name}")
            for name in ("x1", "x2", "g"):
                real(getattr(self, name), f"ScaraConstants.{name}")
        except ConfigError as exc:
            raise ModelError(str(exc)) from None

    def parameters(self) -> tuple[float, float, float, float, float]:
        """p1..p5 of eq. (16) from these constants."""
        mt = self.m3 + self.m4
        p1 = (
            self.I1
            + self.I2
            + self.I3
            + self.I4
            + self.m1 * self.x1**2
            + self.m2 * (self.x2**2 + self.a1**2)
            + mt * (self.a1**2 + self.a2**2)
        )
        p2 = 2.0 * self.a1 * (self.m2 * self.x2 + self.a2 * mt)
        p3 = self.I2 + self.I3 + self.I4 + self.m2 * self.x2**2 + self.a2**2 * mt
        return (p1, p2, p3, mt, self.I4)


@dataclass(frozen=True)
class Scara(Model):
    """The paper's SCARA, eq. (16), with Jacobian (17) (see the module docs for conventions).

    Build it from physical constants, `Scara()` or `Scara(constants=ScaraConstants(m4=4.0))`,
    or from the lumped parameters directly, `Scara.from_parameters([p1, ..., p5])`.
    When `parameters` is given it overrides the p1..p5 derived from `constants`; only
    a1, a2 and g are then taken from `constants`.
    """

    constants: ScaraConstants = field(default_factory=ScaraConstants)
    coriolis_form: Literal["christoffel", "printed"] = "christoffel"
    parameters: tuple[float, float, float, float, float] | None = None
    name: str = "scara"
    _p: tuple[float, float, float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.constants, ScaraConstants):
            raise ModelError(f"Scara constants must be a ScaraConstants, got {self.constants!r}")
        if self.coriolis_form not in ("christoffel", "printed"):
            raise ModelError(
                f"coriolis_form must be 'christoffel' or 'printed', got {self.coriolis_form!r}"
            )
        c = self.constants
        if self.parameters is None:
            if min(c.m1, c.m2, c.m3, c.m4) <= 0 or min(c.I1, c.I2, c.I3, c.I4) <= 0:
                raise ModelError("SCARA masses and inertias must be positive")
        else:
            pv = as_vector(self.parameters, 5, "SCARA parameters p1..p5")
            if pv[3] <= 0 or pv[4] <= 0 or pv[2] <= pv[4] or pv[0] - pv[1] <= 0:
                raise ModelError(
                    f"SCARA parameters {pv.tolist()} give a mass matrix that is not positive definite"
                )
            object.__setattr__(self, "parameters", tuple(float(x) for x in pv))
        object.__setattr__(self, "_p", self.parameters or c.parameters())

    @property
    def p(self) -> tuple[float, float, float, float, float]:
        """p1..p5 of eq. (16)."""
        return self._p

    @classmethod
    def from_parameters(
        cls,
        p: tuple[float, float, float, float, float] | list[float],
        a1: float = 0.5,
        a2: float = 0.4,
        g: float = 9.8,
        coriolis_form: Literal["christoffel", "printed"] = "christoffel",
    ) -> Scara:
        """A SCARA with given p1..p5 (eq. 16) and link lengths a1, a2 (eq. 17)."""
        return cls(
            constants=ScaraConstants(a1=a1, a2=a2, g=g),
            coriolis_form=coriolis_form,
            parameters=tuple(p),  # type: ignore[arg-type]
        )

    def with_coriolis_form(self, form: Literal["christoffel", "printed"]) -> Scara:
        """The same robot with the other Coriolis factorisation."""
        return replace(self, coriolis_form=form)

    @property
    def n_joints(self) -> int:
        return 4

    @property
    def joint_kinds(self) -> tuple[JointKind, ...]:
        return (JointKind.REVOLUTE, JointKind.REVOLUTE, JointKind.PRISMATIC, JointKind.REVOLUTE)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return ("q1", "q2", "q3", "q4")

    def pack(self, frames: Sequence[str] = ()) -> Packed:
        """p1..p5, a1, a2, g, and 1.0 for the printed Coriolis form (else 0.0)."""
        extra = [f for f in frames if f != "tool"]
        if extra:
            raise ModelError(
                f"the closed-form SCARA has only its tool frame; {extra[0]!r} does not exist "
                "(use load('scara_pinocchio') for the frames of every link)"
            )
        c = self.constants
        printed = 1.0 if self.coriolis_form == "printed" else 0.0
        return Packed(floats=np.array([*self.p, c.a1, c.a2, c.g, printed]), workspace=16)

    kernels = ModelKernels(
        mass_matrix=_k.mass_matrix,
        bias_forces=_k.bias_forces,
        mass_and_bias=_k.mass_and_bias,
        gravity=_k.gravity,
        coriolis_matrix=_k.coriolis_matrix,
        solve_mass=_k.solve_mass,
        frame_jacobian=_k.frame_jacobian,
        frame_placement=_k.frame_placement,
        add_frame_wrench=_k.add_frame_wrench,
        forward_dynamics=_k.forward_dynamics,
        momentum_terms=_k.momentum_terms,
    )
