"""Planar n-link revolute arm in closed form.

The arm moves in the x–y plane of its base frame; every joint rotates about +z. Link i has
length lᵢ, mass mᵢ, its centre of mass a distance cᵢ along the link from joint i, and
rotational inertia Iᵢ about the z axis through that centre of mass.

- `gravity_in_plane=True`: a **vertical** plane, y up, gravity −g ŷ;
- `gravity_in_plane=False`: a **horizontal** plane, gravity along −z does no work, G = 0.

With absolute link angles θ = T q (θᵢ = q₁ + … + qᵢ, T lower-triangular ones) and
rᵢₐ = lₐ for a < i, rᵢᵢ = cᵢ (zero for a > i), the centre of mass of link i is
Σₐ rᵢₐ (cos θₐ, sin θₐ). Then with the constant matrices

    W_ab = Σᵢ mᵢ rᵢₐ rᵢb,        μ_a = Σᵢ mᵢ rᵢₐ,

the kinetic energy is ½ θ̇ᵀ D(θ) θ̇ with D = W ∘ cos Δθ + diag(I), (Δθ)_ab = θₐ − θ_b
(W is positive semi-definite and so is cos Δθ, hence D is positive definite when I > 0). In
joint coordinates:

    M(q)    = Tᵀ (W ∘ cos Δθ) T + Tᵀ diag(I) T
    C(q,q̇)  = Tᵀ (W ∘ sin Δθ) diag(T q̇) T        (Christoffel form: Ṁ − 2C skew)
    G(q)    = g Tᵀ (μ ∘ cos θ)                     (zero in a horizontal plane)

The Christoffel symbols of D in θ give C_ab = W_ab sin(θₐ − θ_b) θ̇_b
and a linear change of coordinates carries them over as Tᵀ C T. The tool is the tip of the
last link, at Σₐ lₐ (cos θₐ, sin θₐ), with yaw θₙ. The maths is in
`ndob.models.planar_kernels`; this class holds the constants.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ndob._validate import numeric_array, require_positive
from ndob.contracts import Model, ModelKernels, Packed
from ndob.errors import ConfigError, ModelError, ShapeError
from ndob.models import planar_kernels as _k
from ndob.models.base import FloatArray, JointKind

#: More links than this is a typo (M alone would not fit in memory long before).
MAX_LINKS = 1000


def _positive_tuple(values: object, n: int | None, what: str, strict: bool) -> tuple[float, ...]:
    try:
        arr = np.atleast_1d(numeric_array(values, f"PlanarArm {what}"))
    except ShapeError as exc:
        raise ModelError(str(exc)) from None
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n) or arr.shape[0] == 0:
        raise ModelError(f"PlanarArm {what} must have one entry per link ({n}), got {values!r}")
    bad = ~np.isfinite(arr) | ((arr <= 0) if strict else np.zeros(arr.shape, dtype=bool))
    if np.any(bad):
        raise ModelError(f"PlanarArm {what} must be finite{' and positive' if strict else ''}")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class PlanarArm(Model):
    """Closed-form planar revolute arm (module docs give the equations and conventions)."""

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    com_distances: tuple[float, ...]
    inertias: tuple[float, ...]
    gravity_in_plane: bool = True
    g: float = 9.81
    name: str = "planar"
    _w: FloatArray = field(init=False, repr=False, compare=False)
    _mu: FloatArray = field(init=False, repr=False, compare=False)
    _l: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lengths = _positive_tuple(self.lengths, None, "lengths", strict=True)
        n = len(lengths)
        masses = _positive_tuple(self.masses, n, "masses", strict=True)
        coms = _positive_tuple(self.com_distances, n, "com_distances", strict=False)
        inertias = _positive_tuple(self.inertias, n, "inertias", strict=True)
        if isinstance(self.g, bool) or not isinstance(self.g, int | float) or not self.g >= 0:
            raise ModelError(f"PlanarArm g must be a finite non-negative number, got {self.g!r}")
        if not np.isfinite(self.g):
            raise ModelError(f"PlanarArm g must be a finite non-negative number, got {self.g!r}")
        for name, value in (
            ("lengths", lengths),
            ("masses", masses),
            ("com_distances", coms),
            ("inertias", inertias),
        ):
            object.__setattr__(self, name, value)
        lever = np.tril(np.tile(np.array(lengths), (n, 1)), -1) + np.diag(coms)
        m = np.array(masses)
        object.__setattr__(self, "_w", lever.T @ (m[:, None] * lever))
        object.__setattr__(self, "_mu", lever.T @ m)
        object.__setattr__(self, "_l", np.array(lengths))

    @property
    def n_joints(self) -> int:
        return len(self.lengths)

    @property
    def joint_kinds(self) -> tuple[JointKind, ...]:
        return (JointKind.REVOLUTE,) * self.n_joints

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(f"q{i + 1}" for i in range(self.n_joints))

    def pack(self, frames: Sequence[str] = ()) -> Packed:
        """(in-plane flag, g, I, l, μ, W) as in `ndob.models.planar_kernels`."""
        extra = [f for f in frames if f != "tool"]
        if extra:
            raise ModelError(
                f"the closed-form planar arm has only its tool frame (the tip); {extra[0]!r} "
                "does not exist"
            )
        n = self.n_joints
        flag = 1.0 if self.gravity_in_plane else 0.0
        floats = np.concatenate(
            ([flag, self.g], self.inertias, self._l, self._mu, np.ravel(self._w))
        )
        return Packed(floats=floats, workspace=max(n * n, 6 * n) + n * n)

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


def uniform_rods(
    n: int,
    length: float,
    mass: float,
    gravity_in_plane: bool = True,
    g: float = 9.81,
    name: str | None = None,
) -> PlanarArm:
    """n identical uniform slender rods: cᵢ = l/2, Iᵢ = m l²/12 about the centre."""
    if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 1 <= n <= MAX_LINKS:
        raise ModelError(
            f"a planar arm needs a whole number of links n in 1..{MAX_LINKS}, got {n!r}"
        )
    n = int(n)
    try:
        length, mass = require_positive(length, "length"), require_positive(mass, "mass")
    except ConfigError as exc:
        raise ModelError(f"uniform_rods: {exc}") from None
    return PlanarArm(
        lengths=(length,) * n,
        masses=(mass,) * n,
        com_distances=(0.5 * length,) * n,
        inertias=(mass * length**2 / 12.0,) * n,
        gravity_in_plane=gravity_in_plane,
        g=g,
        name=name or f"planar{n}r",
    )


def planar2r(gravity_in_plane: bool = True) -> PlanarArm:
    """Two uniform rods of 1 m and 1 kg in a vertical plane (g = 9.81 m/s²).

    cᵢ = 0.5 m, Iᵢ = 1/12 kg·m²: the planar elbow manipulator of Spong, Hutchinson and
    Vidyasagar, *Robot Modeling and Control* (2006), ch. 7, with round numbers.
    """
    return uniform_rods(2, 1.0, 1.0, gravity_in_plane=gravity_in_plane, name="planar2r")


def planar_nr(n: int = 3, gravity_in_plane: bool = True) -> PlanarArm:
    """n uniform rods of 0.5 m and 1 kg each in a vertical plane (3 links by default)."""
    return uniform_rods(n, 0.5, 1.0, gravity_in_plane=gravity_in_plane, name=f"planar{n}r")
