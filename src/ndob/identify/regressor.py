"""The regressor: τ = Y(q, q̇, q̈) θ, linear in the standard parameters θ.

For one sample, the n × 14n matrix Y = [Y_rb | Y_a | Y_v | Y_c | Y_o]:

- Y_rb (n × 10n): Pinocchio's joint-torque regressor (`computeJointTorqueRegressor`,
  Pinocchio's `rnea` written as Y_rb π: Atkeson, An, Hollerbach 1986; Carpentier et al.,
  "The Pinocchio C++ library", SII 2019), for the bodies' parameters π in Pinocchio's order
  (`ndob.identify.parameters`);
- Y_a = diag(q̈): armature; Y_v = diag(q̇): viscous friction; Y_o = 1: a constant offset;
- Y_c = diag(s(q̇)): Coulomb friction, with s = sgn, or, with a smoothing velocity ε > 0,
  s(v) = tanh(v / ε) (the same smoothing as `StribeckFriction.smooth_epsilon`).

So the model is τ = rnea(q, q̇, q̈) + a ⊙ q̈ + F_v ⊙ q̇ + F_c ⊙ s(q̇) + o, with rnea of the
bodies π (Pinocchio's rnea includes the armature term itself). The stacked regressor of N
samples has shape (N, n, 14n): sample, joint (row), parameter.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ndob.errors import ConfigError, ModelError
from ndob.identify.parameters import FloatArray, Layout
from ndob.identify.signals import Signals


def coulomb_shape(dq: FloatArray, epsilon: float) -> FloatArray:
    """s(q̇): sgn(q̇) when `epsilon` = 0, else tanh(q̇ / ε) (module docs)."""
    if not (np.isfinite(epsilon) and epsilon >= 0.0):
        raise ConfigError(f"coulomb_epsilon must be a finite number ≥ 0, got {epsilon!r}")
    if epsilon == 0.0:
        return np.sign(dq)
    return np.tanh(np.asarray(dq) / epsilon)


def pin_model_of(model: object) -> pin.Model:
    """The `pinocchio.Model` of an ndob model, or a `ModelError` saying which models work."""
    pm = getattr(model, "pin_model", None)
    if not isinstance(pm, pin.Model):
        raise ModelError(
            f"identification needs a Pinocchio model (a bundled arm, a URDF, MJCF or DH "
            f"model), got {type(model).__name__}"
        )
    return pm


def configurations(model: object, q: FloatArray) -> FloatArray:
    """Pinocchio's configuration vectors (N, nq) for joint positions q (N, n)."""
    pm = pin_model_of(model)
    if pm.nq == pm.nv:
        return np.asarray(q, dtype=float)
    to_config = model.configuration  # type: ignore[attr-defined]
    return np.stack([to_config(row) for row in q])


def rigid_body_regressor(
    model: object, q: FloatArray, dq: FloatArray, ddq: FloatArray
) -> FloatArray:
    """Y_rb stacked over samples, shape (N, n, 10n) (module docs)."""
    pm = pin_model_of(model)
    data = pm.createData()
    configs = configurations(model, q)
    out = np.empty((q.shape[0], pm.nv, 10 * (pm.njoints - 1)))
    regressor = pin.computeJointTorqueRegressor
    for k in range(q.shape[0]):
        out[k] = regressor(pm, data, configs[k], dq[k], ddq[k])
    return out


def joint_regressor(dq: FloatArray, ddq: FloatArray, epsilon: float) -> FloatArray:
    """[Y_a | Y_v | Y_c | Y_o] stacked over samples, shape (N, n, 4n) (module docs)."""
    count, n = dq.shape
    out = np.zeros((count, n, 4 * n))
    rows = np.arange(n)
    out[:, rows, rows] = ddq
    out[:, rows, n + rows] = dq
    out[:, rows, 2 * n + rows] = coulomb_shape(dq, epsilon)
    out[:, rows, 3 * n + rows] = 1.0
    return out


def regressor(model: object, signals: Signals, layout: Layout, epsilon: float) -> FloatArray:
    """The full stacked regressor Y, shape (N, n, 14n), for `signals`."""
    if signals.n_joints != layout.n_joints:
        raise ModelError(
            f"the signals have {signals.n_joints} joints but the model has {layout.n_joints}"
        )
    rigid = rigid_body_regressor(model, signals.q, signals.dq, signals.ddq)
    return np.concatenate([rigid, joint_regressor(signals.dq, signals.ddq, epsilon)], axis=2)


def predict(matrix: FloatArray, theta: FloatArray) -> FloatArray:
    """τ̂ = Y θ per sample and joint, shape (N, n)."""
    return np.einsum("kjp,p->kj", matrix, theta)
