"""The joint-torque regressor that an excitation is designed for, and its base columns.

For a tree of rigid links, the inverse dynamics are linear in the links' inertial
parameters (Atkeson, An, Hollerbach 1986): τ = Y(q, q̇, q̈) π, with 10 parameters per link
in Pinocchio's order and frame (`pin.Inertia.toDynamicParameters`: m, m c_x, m c_y, m c_z,
I_xx, I_xy, I_yy, I_xz, I_yz, I_zz, with c and I about the joint frame's origin).
`pin.computeJointTorqueRegressor` gives Y. Identification also fits per-joint terms that
are linear in their own parameters; the excitation is designed for the same columns:

| joint term  | column of joint j in row j | parameter                         |
|-------------|----------------------------|-----------------------------------|
| `viscous`   | q̇_j                        | F_v,j (N·m·s/rad)                 |
| `coulomb`   | sgn(q̇_j)                   | F_c,j (N·m)                       |
| `offset`    | 1                          | the torque sensor's offset (N·m)  |
| `armature`  | q̈_j                        | the rotor inertia seen at the joint (kg·m²) |

Many of these columns are linear combinations of others on every motion (a link's mass
that no joint lifts, the inertia about an axis that never turns); the *base* columns are a
largest independent subset, found as the identification finds them
(`ndob.identify.base.independent_columns`: columns equilibrated, then QR with column
pivoting, Golub & Van Loan §5.4.2; column k kept when |R_kk| > `BASE_TOLERANCE` · |R_11|,
as in Gautier's numerical base parameters, J. Robotic Systems 8(4), 1991) on the regressor
stacked over random states. The joint terms' columns are `ndob.identify.regressor`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ndob._validate import FloatArray
from ndob.errors import ConfigError
from ndob.identify.base import independent_columns
from ndob.identify.regressor import joint_regressor, pin_model_of

#: The per-joint terms a regressor may carry, in column order after the links' parameters.
JOINT_TERMS = ("viscous", "coulomb", "offset", "armature")
#: Each term's block in `ndob.identify.regressor.joint_regressor` ([armature | viscous |
#: Coulomb | offset], n columns each).
_JOINT_BLOCK = {"armature": 0, "viscous": 1, "coulomb": 2, "offset": 3}
#: Pinocchio's order of a link's 10 parameters.
LINK_PARAMETERS = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
#: Relative threshold on |R_kk| / |R_11| of the pivoted QR for a column to be a base column.
BASE_TOLERANCE = 1e-8
#: Random states used to find the base columns (at least this many, and 4 × the columns).
BASE_STATES = 200


def pinocchio_of(model: object) -> pin.Model:
    """The `pinocchio.Model` inside an ndob `PinocchioModel` (`ndob.identify`'s check)."""
    return pin_model_of(model)


def check_terms(terms: Sequence[str], where: str = "joint_terms") -> tuple[str, ...]:
    """`terms` as a tuple in `JOINT_TERMS` order; unknown or repeated names are refused."""
    if isinstance(terms, str) or not all(isinstance(t, str) for t in terms):
        raise ConfigError(f"{where} must be a list of names from {', '.join(JOINT_TERMS)}")
    for t in terms:
        if t not in JOINT_TERMS:
            raise ConfigError(f"{where}: {t!r} is not one of {', '.join(JOINT_TERMS)}")
    if len(set(terms)) != len(terms):
        raise ConfigError(f"{where} names a term twice: {list(terms)}")
    return tuple(t for t in JOINT_TERMS if t in terms)


@dataclass(frozen=True)
class Regressor:
    """Y(q, q̇, q̈) of one robot with `terms` appended (module docs); `columns` names each."""

    pin_model: pin.Model
    terms: tuple[str, ...]

    def __post_init__(self) -> None:
        pm = self.pin_model
        object.__setattr__(self, "_plain", pm.nq == pm.nv)  # no (cos, sin) joints

    @property
    def n_joints(self) -> int:
        return int(self.pin_model.nv)

    @property
    def n_link_columns(self) -> int:
        return 10 * (self.pin_model.njoints - 1)

    @property
    def n_columns(self) -> int:
        return self.n_link_columns + len(self.terms) * self.n_joints

    @property
    def columns(self) -> tuple[str, ...]:
        pm = self.pin_model
        names = [f"{pm.names[j]}.{p}" for j in range(1, pm.njoints) for p in LINK_PARAMETERS]
        names += [f"{pm.names[j + 1]}.{t}" for t in self.terms for j in range(self.n_joints)]
        return tuple(names)

    def term_column(self, term: str, joint: int) -> int:
        """The column of `term` for joint `joint` (0-based)."""
        return self.n_link_columns + self.terms.index(term) * self.n_joints + joint

    def configuration(self, q: FloatArray) -> FloatArray:
        """Pinocchio's q for joint angles q (cos, sin for unbounded revolute joints)."""
        if self._plain:  # type: ignore[attr-defined]
            return q
        pm = self.pin_model
        out = np.empty(pm.nq)
        for jid in range(1, pm.njoints):
            joint = pm.joints[jid]
            if joint.nq == 2:
                out[joint.idx_q] = np.cos(q[joint.idx_v])
                out[joint.idx_q + 1] = np.sin(q[joint.idx_v])
            else:
                out[joint.idx_q] = q[joint.idx_v]
        return out

    def links(self, data: pin.Data, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """The links' columns at one state, (n, 10 · links), a fresh array."""
        return np.array(
            pin.computeJointTorqueRegressor(self.pin_model, data, self.configuration(q), dq, ddq)
        )

    def stacked(self, q: FloatArray, dq: FloatArray, ddq: FloatArray) -> FloatArray:
        """Y at K states (each (K, n)) stacked sample by sample: (K · n, columns)."""
        n, k = self.n_joints, q.shape[0]
        data = self.pin_model.createData()
        out = np.zeros((k * n, self.n_columns))
        for s in range(k):
            rows = slice(s * n, (s + 1) * n)
            out[rows, : self.n_link_columns] = self.links(data, q[s], dq[s], ddq[s])
        if self.terms:  # the identification's own joint columns, sgn for Coulomb (ε = 0)
            joint = joint_regressor(dq, ddq, 0.0).reshape(k * n, 4 * n)
            for term in self.terms:
                block = _JOINT_BLOCK[term] * n
                start = self.term_column(term, 0)
                out[:, start : start + n] = joint[:, block : block + n]
        return out


def random_states(
    lower: FloatArray,
    upper: FloatArray,
    speed: FloatArray,
    accel: FloatArray,
    count: int,
    seed: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """`count` states with q uniform in [lower, upper], q̇ and q̈ uniform within ± the limits."""
    rng = np.random.default_rng(seed)
    n = lower.size
    q = rng.uniform(lower, upper, (count, n))
    dq = rng.uniform(-speed, speed, (count, n))
    ddq = rng.uniform(-accel, accel, (count, n))
    return q, dq, ddq


def base_columns(stacked: FloatArray, tolerance: float = BASE_TOLERANCE) -> tuple[int, ...]:
    """The base columns of a regressor stacked over states rich enough to show every
    independent direction, in increasing order: `ndob.identify.base.independent_columns`,
    the identification's own rank decision."""
    independent, _, _ = independent_columns(stacked, tolerance)
    if independent.size == 0:
        raise ConfigError("the regressor is zero on every state: no parameter can be seen")
    return tuple(int(c) for c in independent)
