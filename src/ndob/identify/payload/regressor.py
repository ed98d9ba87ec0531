"""The torque a load at the tool adds, linear in its 10 inertial parameters.

A rigid load fixed to the tool frame F, with spatial velocity v_F and acceleration a_F of F
(gravity included as an upward acceleration of the base, so a_F is "a − g"), needs the
spatial force f_F = Y(v_F, a_F) π expressed in F (Newton–Euler for one body; Pinocchio's
`bodyRegressor`, e.g. Kubus, Kröger, Wahl, "On-line estimation of inertial parameters using
a recursive total least-squares approach", IEEE/RSJ IROS 2008). The joints provide it
through the frame Jacobian in F's own axes:

    τ_load = J_F(q)ᵀ Y(v_F, a_F) π,    π = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)

with c the load's centre of mass in F and I its rotational inertia about F's origin in
F's axes (Pinocchio's `Inertia.toDynamicParameters` order). One `pin.rnea` call per
sample gives v_F, a_F (`frameBodyRegressor` reads them from its data) and, with the same
call, the unloaded model's torque M q̈ + C q̇ + G.

Per-joint nuisance terms (viscous, Coulomb, offset), fitted beside the load when the
unloaded model's friction is not known, are the columns of `ndob.identify.excite.regressor`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ndob._validate import FloatArray
from ndob.errors import ConfigError

#: The load's parameters, in the order of π (module docs).
PARAMETERS = ("m", "m c_x", "m c_y", "m c_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
#: Nuisance terms a payload fit may add per joint.
NUISANCE = ("viscous", "coulomb", "offset")


def load_regressor(
    model: object, frame_id: int, q: FloatArray, dq: FloatArray, ddq: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(Y_load stacked sample by sample (K · n, 10), the unloaded model's torque (K, n))."""
    pm = model.pin_model  # type: ignore[attr-defined]
    data = pm.createData()
    k, n = q.shape
    rows = np.empty((k * n, 10))
    rigid = np.empty((k, n))
    for s in range(k):
        config = model.configuration(q[s])  # type: ignore[attr-defined]
        rigid[s] = pin.rnea(pm, data, config, dq[s], ddq[s])
        body = pin.frameBodyRegressor(pm, data, frame_id)
        jac = pin.computeFrameJacobian(pm, data, config, frame_id, pin.LOCAL)
        rows[s * n : (s + 1) * n] = jac.T @ body
    return rows, rigid


def nuisance_columns(terms: tuple[str, ...], dq: FloatArray) -> tuple[FloatArray, list[str]]:
    """Columns (K · n, len(terms) · n) of the per-joint nuisance terms, and their names."""
    k, n = dq.shape
    values = {"viscous": dq, "coulomb": np.sign(dq), "offset": np.ones_like(dq)}
    cols = np.zeros((k * n, len(terms) * n))
    names = []
    for i, term in enumerate(terms):
        if term not in values:
            raise ConfigError(f"nuisance term {term!r} is not one of {', '.join(NUISANCE)}")
        for j in range(n):
            cols[j::n, i * n + j] = values[term][:, j]
            names.append(f"joint {j + 1} {term}")
    return cols, names


def known_torque(
    disturbance: object, model: object, t: FloatArray, q: FloatArray, dq: FloatArray
) -> FloatArray:
    """τ_d of a memoryless disturbance term (friction of the unloaded model) at each sample."""
    n = q.shape[1]
    if disturbance is None:
        return np.zeros_like(q)
    pack = getattr(disturbance, "pack", None)
    if pack is None or not hasattr(disturbance, "torque"):
        raise ConfigError(
            f"friction must be an ndob disturbance term (e.g. StribeckFriction) or None, got "
            f"{type(disturbance).__name__}"
        )
    if pack(n).state > 0:
        raise ConfigError(
            f"friction {type(disturbance).__name__} has internal states (presliding memory) "
            "that a log does not record; give a memoryless term, or fit nuisance terms instead"
        )
    return np.array([disturbance.torque(t[s], q[s], dq[s], model) for s in range(t.size)])  # type: ignore[attr-defined]
