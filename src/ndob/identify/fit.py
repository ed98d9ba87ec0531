"""One identification: from `Signals` and a prior model to standard parameters and friction.

`identify(model, signals, options)` runs, in order (docs/identification.md):

1. the regressor Y (N, n, 14n) of the signals (`ndob.identify.regressor`); a joint whose
   range of motion is below `min_motion` is taken as still (its q̇ and q̈ set to 0: what
   its sensors show then is noise);
2. the structural base parameters at random states (`ndob.identify.base`), then the
   **data check**: the base parameters the signals cannot see, and the condition number of
   the column-scaled base regressor. Unseen parameters are refused
   (`on_rank_deficiency = "refuse"`, an `IdentificationError` naming them) or left to the
   prior (`"prior"`, reported);
3. two-step weighted least squares of the seen base parameters, with standard errors
   (`ndob.identify.least_squares`);
4. the physically consistent standard parameters (`ndob.identify.consistency`), the model's
   inertias, armature, viscous and Coulomb friction and offsets;
5. each nonlinear friction form requested, per joint, on the residual the consistent
   rigid body and armature leave (`ndob.identify.friction`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ndob.errors import ConfigError, IdentificationError
from ndob.identify.base import (
    RANK_TOLERANCE,
    BaseParameters,
    DataCheck,
    check_data,
    describe_unseen,
    still_joints,
    structural_base,
)
from ndob.identify.consistency import (
    ConsistencyOptions,
    ConsistentFit,
    complete,
    consistent_fit,
    reduce,
)
from ndob.identify.friction import FORMS, NONLINEAR, JointFriction, evaluate, fit_joint
from ndob.identify.least_squares import (
    LinearFit,
    correlation_time,
    reduce_data,
    weighted_least_squares,
)
from ndob.identify.parameters import (
    FloatArray,
    Layout,
    layout_of,
    min_eigenvalues,
    parameter_scales,
    prior_vector,
)
from ndob.identify.regressor import pin_model_of, predict, regressor
from ndob.identify.signals import Signals

RANK_POLICIES = ("refuse", "prior")
#: The smallest residual weight σ_j of the consistency problem, relative to joint j's RMS τ.
SIGMA_FLOOR = 1e-4


@dataclass(frozen=True)
class IdentifyOptions:
    """The choices of one identification (each printed in the report).

    `coulomb_epsilon` (rad/s): s(q̇) = tanh(q̇/ε), 0 for sgn; `rank_tolerance`: relative, of
    every rank decision; `min_motion` (rad or m): a joint moving less is still;
    `on_rank_deficiency`: "refuse" or "prior"; `forms`: friction forms to fit (the linear
    `viscous_coulomb` always is); `seed`: the random states of the structural base.
    """

    coulomb_epsilon: float = 0.01
    rank_tolerance: float = RANK_TOLERANCE
    min_motion: float = 0.01
    on_rank_deficiency: str = "refuse"
    forms: tuple[str, ...] = ("viscous_coulomb",)
    consistency: ConsistencyOptions = field(default_factory=ConsistencyOptions)
    seed: int = 0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.coulomb_epsilon) and self.coulomb_epsilon >= 0):
            raise ConfigError(f"coulomb_epsilon must be ≥ 0 rad/s, got {self.coulomb_epsilon!r}")
        if not (np.isfinite(self.rank_tolerance) and 0 < self.rank_tolerance < 1):
            raise ConfigError(f"rank_tolerance must be in (0, 1), got {self.rank_tolerance!r}")
        if not (np.isfinite(self.min_motion) and self.min_motion >= 0):
            raise ConfigError(f"min_motion must be ≥ 0, got {self.min_motion!r}")
        if self.on_rank_deficiency not in RANK_POLICIES:
            raise ConfigError(
                f"on_rank_deficiency must be one of {', '.join(RANK_POLICIES)}, "
                f"got {self.on_rank_deficiency!r}"
            )
        unknown = [f for f in self.forms if f not in FORMS]
        if unknown or not self.forms:
            raise ConfigError(
                f"friction forms must be a non-empty list of {', '.join(FORMS)}, got {list(self.forms)}"
            )


@dataclass(frozen=True, eq=False)
class Identification:
    """What `identify` found (module docs). θ vectors follow `layout`."""

    layout: Layout
    prior: FloatArray
    scales: FloatArray
    base: BaseParameters
    check: DataCheck
    seen: tuple[int, ...]  # base parameters fitted by least squares
    wls: LinearFit
    unconstrained: FloatArray  # the WLS fit completed toward the prior (no constraints)
    consistent: ConsistentFit
    friction: dict[str, tuple[JointFriction, ...]]
    options: IdentifyOptions
    samples: int

    @property
    def theta(self) -> FloatArray:
        """The consistent standard parameters (the identified model's)."""
        return self.consistent.theta

    def rigid_theta(self) -> FloatArray:
        """θ with viscous, Coulomb and offset zeroed: the rigid body and armature alone."""
        out = self.theta.copy()
        for group in ("viscous", "coulomb", "offset"):
            out[self.layout.group(group)] = 0.0
        return out

    def predict(self, matrix: FloatArray, dq: FloatArray, form: str) -> FloatArray:
        """τ̂ (N, n) of `form` from a stacked regressor (N, n, 14n) and the velocities."""
        if form == "viscous_coulomb":
            return predict(matrix, self.theta)
        if form not in self.friction:
            raise ConfigError(f"friction form {form!r} was not fitted (fitted: {self.forms})")
        out = predict(matrix, self.rigid_theta())
        eps = self.options.coulomb_epsilon
        for j, joint in enumerate(self.friction[form]):
            out[:, j] += evaluate(form, dq[:, j], joint.params, eps) + joint.offset
        return out

    @property
    def forms(self) -> tuple[str, ...]:
        return ("viscous_coulomb", *self.friction)

    @property
    def base_estimate(self) -> FloatArray:
        """β̂ of the seen base parameters (WLS)."""
        return self.wls.estimate

    def min_eigenvalues(self) -> dict[str, FloatArray]:
        """The smallest pseudo-inertia eigenvalue per body: prior, WLS completed, consistent."""
        return {
            "prior": min_eigenvalues(self.prior, self.layout),
            "least squares": min_eigenvalues(self.unconstrained, self.layout),
            "consistent": self.consistent.min_eigenvalues,
        }


def _still(signals: Signals, names: tuple[str, ...]) -> Signals:
    if not names:
        return signals
    dq, ddq = signals.dq.copy(), signals.ddq.copy()
    for name in names:
        j = signals.joint_names.index(name)
        dq[:, j] = 0.0
        ddq[:, j] = 0.0
    info = {**signals.info, "still_joints": list(names)}
    return Signals(signals.time, signals.q, dq, ddq, signals.tau, signals.joint_names, info)


def identify(
    model: object,
    signals: Signals,
    options: IdentifyOptions | None = None,
    matrix: FloatArray | None = None,
    base: BaseParameters | None = None,
) -> Identification:
    """Identify `model`'s parameters from `signals` (module docs). `matrix`: the signals'
    regressor if already computed (recomputed when a joint is still); `base`: the model's
    structural base parameters if already computed with the same options."""
    options = options or IdentifyOptions()
    pm = pin_model_of(model)
    layout = layout_of(pm)
    if signals.n_joints != layout.n_joints:
        raise IdentificationError(
            f"the log has {signals.n_joints} joints but the model has {layout.n_joints}"
        )
    still = still_joints(signals.q, signals.joint_names, options.min_motion)
    signals = _still(signals, still)
    eps = options.coulomb_epsilon
    if matrix is None or still:
        matrix = regressor(model, signals, layout, eps)
    if base is None:
        rng = np.random.default_rng(options.seed)
        base = structural_base(model, layout, eps, rng, options.rank_tolerance)
    reduced = reduce_data(matrix, signals.tau)
    check = check_data(reduced, base, options.rank_tolerance, still)
    if check.unseen or still:
        if options.on_rank_deficiency == "refuse":
            raise IdentificationError(
                f"{describe_unseen(base, check)}. Record a log that moves every joint, or set "
                "[identify] on_rank_deficiency = 'prior' to keep what it cannot see at the prior"
            )
    seen = tuple(k for k in range(base.rank) if k not in check.unseen)
    columns = [base.independent[k] for k in seen]
    wls = weighted_least_squares(reduced, columns)
    residual = (signals.tau - predict(matrix[..., columns], wls.estimate)) / wls.sigma
    wls = replace(wls, correlation_time=correlation_time(residual))
    prior = prior_vector(pm)
    rms = lambda x: np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))  # noqa: E731
    scales = parameter_scales(prior, layout, rms(signals.tau), rms(signals.dq), rms(signals.ddq))
    # The weights' floor matters for noise-free data only, whose σ is round-off: the
    # conic program then stays well scaled (module docs of ndob.identify.consistency).
    weights = np.maximum(wls.sigma, SIGMA_FLOOR * np.maximum(rms(signals.tau), 1e-300))
    consistent = consistent_fit(
        reduce(reduced, weights), layout, prior, scales, options.consistency
    )
    unconstrained = complete(wls.estimate, base.combination[list(seen)], prior, scales)
    friction: dict[str, tuple[JointFriction, ...]] = {}
    nonlinear = [f for f in options.forms if f in NONLINEAR]
    if nonlinear:
        theta = consistent.theta
        rigid = theta.copy()
        for group in ("viscous", "coulomb", "offset"):
            rigid[layout.group(group)] = 0.0
        residual = signals.tau - predict(matrix, rigid)
        fc, fv = theta[layout.group("coulomb")], theta[layout.group("viscous")]
        for form in nonlinear:
            friction[form] = tuple(
                fit_joint(form, signals.dq[:, j], residual[:, j], eps, float(fc[j]), float(fv[j]))
                for j in range(layout.n_joints)
            )
    return Identification(
        layout,
        prior,
        scales,
        base,
        check,
        seen,
        wls,
        unconstrained,
        consistent,
        friction,
        options,
        signals.n_samples,
    )
