"""Base parameters: the combinations of θ that joint torques can reveal (Gautier & Khalil).

Many standard parameters never change a joint torque (the mass of the first link of a
fixed-base arm) or change it only in fixed combinations (a link's mass and the next link's
first moment along a joint offset). The **base parameters** β = K θ are a minimal set of
such combinations with Y θ = Y_b β for every motion (M. Gautier, W. Khalil, "Direct
calculation of minimum set of inertial parameters of serial robots", IEEE T-RA 6(3), 1990;
numerically: M. Gautier, "Numerical calculation of the base inertial parameters of robots",
J. Robotic Systems 8(4), 1991).

Numerically (`structural_base`): stack the regressor W at random states (q uniform within
the joint limits, or ±π where unbounded; q̇, q̈ standard normal), scale every column to unit
norm (so units do not decide the rank), and take a QR decomposition with column pivoting,
W_s P = Q R. Columns of norm ≤ `tolerance` × the largest are **unseen** (no effect on any
torque). The rank r is the number of |R_kk| > `tolerance` × |R_00|; the first r pivots are
the independent columns b, the others d are regrouped into them: W_d = W_b K_d (least
squares, exact up to round-off), so

    β = θ_b + K_d θ_d,   Y θ = Y_b β.

`check_data` then asks whether a log excites every base parameter: the same pivoted QR on
the log's column-scaled base regressor; base parameters beyond its rank are ones the log
cannot see, and the identification refuses, naming them (or, if asked, leaves them to the
prior: `ndob.identify.consistency`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from ndob.errors import IdentificationError
from ndob.identify.least_squares import Reduced
from ndob.identify.parameters import FloatArray, IntArray, Layout
from ndob.identify.regressor import joint_regressor, pin_model_of

#: Default relative tolerance of the rank decisions (|R_kk| / |R_00| of the scaled QR).
RANK_TOLERANCE = 1e-8
#: Random states stacked for the structural rank.
STRUCTURAL_SAMPLES = 200


@dataclass(frozen=True)
class BaseParameters:
    """β = K θ (module docs). Indices are into the standard θ of `layout`."""

    layout: Layout
    independent: tuple[int, ...]
    dependent: tuple[int, ...]
    unseen: tuple[int, ...]
    combination: FloatArray  # K, shape (r, size of θ)
    tolerance: float

    @property
    def rank(self) -> int:
        return len(self.independent)

    def of(self, theta: FloatArray) -> FloatArray:
        """β of a standard parameter vector."""
        return self.combination @ np.asarray(theta, dtype=float)

    def columns(self, matrix: FloatArray) -> FloatArray:
        """The base regressor Y_b: the independent columns of a stacked Y (…, 14n)."""
        return matrix[..., list(self.independent)]

    def expression(self, k: int, digits: int = 4) -> str:
        """Base parameter k as text, e.g. `panda_link2.Izz + 0.316 panda_link3.mcz + …`."""
        names = self.layout.names
        row = self.combination[k]
        lead = self.independent[k]
        terms = [names[lead]]
        for j in np.flatnonzero(np.abs(row) > 1e-10):
            if j == lead:
                continue
            c = float(row[j])
            sign = "−" if c < 0 else "+"
            terms.append(f"{sign} {abs(c):.{digits}g} {names[j]}")
        return " ".join(terms)

    @property
    def names(self) -> tuple[str, ...]:
        """Each base parameter's leading standard parameter (its independent column)."""
        return tuple(self.layout.names[i] for i in self.independent)

    @property
    def unseen_names(self) -> tuple[str, ...]:
        return tuple(self.layout.names[i] for i in self.unseen)


def random_states(
    pin_model: pin.Model, count: int, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """q within the joint limits (±π where unbounded), q̇ and q̈ standard normal; (count, n)."""
    n = pin_model.nv
    low = np.array(pin_model.lowerPositionLimit[:n], dtype=float)
    high = np.array(pin_model.upperPositionLimit[:n], dtype=float)
    if pin_model.nq != pin_model.nv:  # (cos, sin) joints: no usable limits per joint
        low, high = np.full(n, -np.pi), np.full(n, np.pi)
    bad = ~(np.isfinite(low) & np.isfinite(high) & (high > low)) | (high - low > 1e6)
    low[bad], high[bad] = -np.pi, np.pi
    q = rng.uniform(low, high, (count, n))
    return q, rng.standard_normal((count, n)), rng.standard_normal((count, n))


def _scaled(matrix: FloatArray, tolerance: float) -> tuple[IntArray, FloatArray, FloatArray]:
    """(columns kept, their norms, the scaled matrix); a column of relative norm ≤ tol drops."""
    norms = np.linalg.norm(matrix, axis=0)
    top = float(norms.max()) if norms.size else 0.0
    kept = np.flatnonzero(norms > tolerance * top) if top > 0 else np.zeros(0, int)
    return kept, norms[kept], matrix[:, kept] / norms[kept]


def _pivoted_rank(scaled: FloatArray, tolerance: float) -> tuple[IntArray, int, FloatArray]:
    """(pivot order, rank, |diag R|) of the QR with column pivoting of `scaled`."""
    _, r, pivots = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > tolerance * diag[0])) if diag.size and diag[0] > 0 else 0
    return pivots, rank, diag


def independent_columns(
    stacked: FloatArray, tolerance: float = RANK_TOLERANCE
) -> tuple[IntArray, IntArray, IntArray]:
    """(independent, dependent, kept) columns of a stacked regressor, each sorted: columns of
    relative norm ≤ `tolerance` are dropped, the rest equilibrated to unit norm and split by
    QR with column pivoting at |R_kk| > `tolerance` |R_11| (the module docs)."""
    kept, _, scaled = _scaled(stacked, tolerance)
    pivots, rank, _ = _pivoted_rank(scaled, tolerance)
    return np.sort(kept[pivots[:rank]]), np.sort(kept[pivots[rank:]]), kept


def structural_base(
    model: object,
    layout: Layout,
    epsilon: float,
    rng: np.random.Generator,
    tolerance: float = RANK_TOLERANCE,
    samples: int = STRUCTURAL_SAMPLES,
) -> BaseParameters:
    """The base parameters of `model` (module docs), from `samples` random states."""
    from ndob.identify.regressor import rigid_body_regressor

    pm = pin_model_of(model)
    q, dq, ddq = random_states(pm, samples, rng)
    stacked = np.concatenate(
        [rigid_body_regressor(model, q, dq, ddq), joint_regressor(dq, ddq, epsilon)], axis=2
    ).reshape(-1, layout.size)
    independent, dependent, kept = independent_columns(stacked, tolerance)
    unseen = np.setdiff1d(np.arange(layout.size), kept)
    rank = independent.size
    k_d, *_ = np.linalg.lstsq(stacked[:, independent], stacked[:, dependent], rcond=None)
    combination = np.zeros((rank, layout.size))
    combination[np.arange(rank), independent] = 1.0
    combination[:, dependent] = np.where(np.abs(k_d) > 1e-12, k_d, 0.0)
    return BaseParameters(
        layout,
        tuple(int(i) for i in independent),
        tuple(int(i) for i in dependent),
        tuple(int(i) for i in unseen),
        combination,
        tolerance,
    )


@dataclass(frozen=True)
class DataCheck:
    """What a log excites: the base parameters it cannot see, and the condition number."""

    unseen: tuple[int, ...]  # indices into the base parameters
    still_joints: tuple[str, ...]
    condition: float
    rows: int


def check_data(
    reduced: Reduced,
    base: BaseParameters,
    tolerance: float,
    still_joints: tuple[str, ...] = (),
) -> DataCheck:
    """Which base parameters a log's reduced regressor (`Reduced`) cannot see."""
    rows = reduced.samples * reduced.n_joints
    if rows < base.rank:
        raise IdentificationError(
            f"the log is too short to identify anything: {reduced.samples} samples × "
            f"{reduced.n_joints} joints give {rows} equations for {base.rank} base parameters"
        )
    flat, _ = reduced.rows(list(base.independent))
    norms = np.linalg.norm(flat, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    pivots, rank, diag = _pivoted_rank(flat / scale, tolerance)
    unseen = tuple(sorted(int(k) for k in pivots[rank:]))
    seen = diag[:rank]
    condition = float(seen[0] / seen[-1]) if rank else float("inf")
    return DataCheck(unseen, still_joints, condition, rows)


def describe_unseen(base: BaseParameters, check: DataCheck, limit: int = 12) -> str:
    """One sentence naming what the log cannot see (for errors and reports)."""
    parts = []
    if check.still_joints:
        parts.append(f"joint(s) {', '.join(check.still_joints)} never move")
    shown = [base.expression(k, 3) for k in check.unseen[:limit]]
    more = f" and {len(check.unseen) - limit} more" if len(check.unseen) > limit else ""
    parts.append(
        f"the log cannot see {len(check.unseen)} of {base.rank} base parameters: "
        + "; ".join(shown)
        + more
    )
    return ", so ".join(parts) if check.still_joints else parts[0]


def still_joints(q: FloatArray, names: tuple[str, ...], min_motion: float) -> tuple[str, ...]:
    """Joints whose range of motion in the log is below `min_motion` (rad or m)."""
    span = np.ptp(q, axis=0) if q.size else np.zeros(len(names))
    return tuple(name for name, s in zip(names, span, strict=True) if s < min_motion)


__all__ = [
    "RANK_TOLERANCE",
    "BaseParameters",
    "DataCheck",
    "check_data",
    "describe_unseen",
    "random_states",
    "still_joints",
    "structural_base",
]
