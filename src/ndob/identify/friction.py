"""Joint friction forms beyond the linear viscous + Coulomb pair, fitted per joint.

The torque friction costs the joint (positive along q̇; the disturbance it makes is
τ_d = −τ_f), for joint velocity v:

- `viscous_coulomb` (linear, fitted with the inertial parameters): τ_f = F_v v + F_c s(v),
  s = sgn or tanh(v/ε) (`ndob.identify.regressor`);
- `stribeck`, eq. (18) of the paper as `ndob.disturbances.StribeckFriction` computes it:
  τ_f = F_c s(v) [1 − e(v)] + F_s s(v) e(v) + F_v v, e(v) = exp(−v²/v_s²);
- `sigmoid`, Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, RA-L 4(4), 2019:
  τ_f = φ₁ / (1 + exp(−φ₂ (v + φ₃))) − φ₁ / (1 + exp(−φ₂ φ₃)),
  a smooth step of height φ₁ and slope φ₂, centred at −φ₃, shifted so that τ_f(0) = 0.

The nonlinear forms are fitted by `scipy.optimize.least_squares` (trust-region reflective,
bounds below) per joint, to the residual r_j = τ_j − [Y_rb θ + a ⊙ q̈]_j that the rigid
body and armature of the consistent fit leave, together with the joint's constant offset
o_j (the model is τ_j = [Y_rb θ + a q̈]_j + τ_f(q̇_j) + o_j). Bounds: F_c, F_s, F_v ≥ 0,
v_s ≥ `MIN_VELOCITY`; φ₁ ≥ 0, φ₂ ≥ `MIN_SLOPE`, φ₃ free. Several starts are tried (listed in
`_starts`) and the lowest cost kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ndob.errors import ConfigError
from ndob.identify.parameters import FloatArray
from ndob.identify.regressor import coulomb_shape

FORMS = ("viscous_coulomb", "stribeck", "sigmoid")
NONLINEAR = ("stribeck", "sigmoid")
#: The parameters of each form, per joint, in the order of the fitted vectors.
FORM_PARAMETERS = {
    "viscous_coulomb": ("viscous", "coulomb"),
    "stribeck": ("coulomb", "static", "viscous", "stribeck_velocity"),
    "sigmoid": ("phi1", "phi2", "phi3"),
}
FORM_UNITS = {
    "viscous": "N·m·s/rad",
    "coulomb": "N·m",
    "static": "N·m",
    "stribeck_velocity": "rad/s",
    "phi1": "N·m",
    "phi2": "s/rad",
    "phi3": "rad/s",
    "offset": "N·m",
}
MIN_VELOCITY = 1e-4
MIN_SLOPE = 1e-3


def stribeck(v: FloatArray, params: FloatArray, epsilon: float = 0.0) -> FloatArray:
    """Eq. (18) at velocities v by `StribeckFriction`'s own kernel: params = (F_c, F_s, F_v,
    v_s); s = sgn (ε = 0) or tanh(v/ε). (One joint's parameters broadcast over the samples,
    which the kernel takes as joints.)"""
    from ndob.disturbances import StribeckFriction

    fc, fs, fv, vs = (float(p) for p in params)
    term = StribeckFriction((fc,), (fs,), (fv,), (vs,), smooth_epsilon=epsilon or None)
    flat = np.ascontiguousarray(v, dtype=float).ravel()
    return term.friction_torque(flat).reshape(np.shape(v))


def sigmoid(v: FloatArray, params: FloatArray) -> FloatArray:
    """Gaz et al. (2019) at velocities v by `SigmoidFriction`'s own kernel: params = (φ₁,
    φ₂, φ₃) (module docs)."""
    from ndob.disturbances import SigmoidFriction

    p1, p2, p3 = (float(p) for p in params)
    flat = np.ascontiguousarray(v, dtype=float).ravel()
    return SigmoidFriction((p1,), (p2,), (p3,)).friction_torque(flat).reshape(np.shape(v))


def evaluate(form: str, v: FloatArray, params: FloatArray, epsilon: float) -> FloatArray:
    """τ_f of one joint's `form` at velocities v."""
    if form == "viscous_coulomb":
        return params[0] * np.asarray(v) + params[1] * coulomb_shape(v, epsilon)
    if form == "stribeck":
        # stored as (F_c, F_s, F_v, v_s), the order of StribeckFriction's fields
        return stribeck(v, params, epsilon)
    if form == "sigmoid":
        return sigmoid(v, params)
    raise ConfigError(f"unknown friction form {form!r}; the forms are {', '.join(FORMS)}")


@dataclass(frozen=True)
class JointFriction:
    """One joint's fitted form: its parameters (`FORM_PARAMETERS` order) and offset."""

    form: str
    params: FloatArray
    offset: float
    cost: float


def _starts(form: str, v: FloatArray, target: FloatArray, fc: float, fv: float) -> list[FloatArray]:
    """Two starting points per form, scaled to the joint's speeds and torques."""
    speed = float(np.percentile(np.abs(v), 90)) or 1.0
    height = max(float(np.percentile(np.abs(target), 90)), 1e-6)
    coulomb = max(fc, 1e-6)
    if form == "stribeck":  # F_s = F_c at v_s = 2 % of the speed; F_s = 1.5 F_c at 10 %
        return [
            np.array([coulomb, coulomb, max(fv, 0.0), 0.02 * speed]),
            np.array([coulomb, 1.5 * coulomb, max(fv, 0.0), 0.1 * speed]),
        ]
    return [np.array([2 * height, slope / speed, 0.0]) for slope in (20.0, 100.0)]


def _jacobian(form: str, v: FloatArray, x: FloatArray, epsilon: float) -> FloatArray:
    """∂(τ_f + o)/∂(params, o), shape (N, len(x))."""
    out = np.empty((v.size, x.size))
    if form == "stribeck":
        fc, fs, _, vs = x[:4]
        e = np.exp(-((v / vs) ** 2))
        s = coulomb_shape(v, epsilon)
        out[:, 0] = s * (1.0 - e)
        out[:, 1] = s * e
        out[:, 2] = v
        out[:, 3] = (fs - fc) * s * e * 2.0 * v**2 / vs**3
    else:
        p1, p2, p3 = x[:3]
        lx = 0.5 * (1.0 + np.tanh(0.5 * p2 * (v + p3)))
        ly = 0.5 * (1.0 + np.tanh(0.5 * p2 * p3))
        dx, dy = lx * (1.0 - lx), ly * (1.0 - ly)
        out[:, 0] = lx - ly
        out[:, 1] = p1 * (dx * (v + p3) - dy * p3)
        out[:, 2] = p1 * p2 * (dx - dy)
    out[:, -1] = 1.0
    return out


def fit_joint(
    form: str,
    v: FloatArray,
    target: FloatArray,
    epsilon: float,
    guess_coulomb: float = 0.0,
    guess_viscous: float = 0.0,
) -> JointFriction:
    """τ_f + o fitted to `target` at velocities `v` (one joint; module docs)."""
    if form not in NONLINEAR:
        raise ConfigError(f"fit_joint fits {', '.join(NONLINEAR)}, not {form!r}")
    v = np.asarray(v, dtype=float)
    target = np.asarray(target, dtype=float)
    if form == "stribeck":
        low = np.array([0.0, 0.0, 0.0, MIN_VELOCITY, -np.inf])
        high = np.full(5, np.inf)
    else:
        low = np.array([0.0, MIN_SLOPE, -np.inf, -np.inf])
        high = np.full(4, np.inf)

    def residual(x: FloatArray) -> FloatArray:
        return evaluate(form, v, x[:-1], epsilon) + x[-1] - target

    def jacobian(x: FloatArray) -> FloatArray:
        return _jacobian(form, v, x, epsilon)

    best = None
    for start in _starts(form, v, target, guess_coulomb, guess_viscous):
        x0 = np.clip(np.append(start, float(np.mean(target))), low, high)
        x0 = np.where(np.isfinite(x0), x0, 0.0)
        result = least_squares(
            residual,
            x0,
            jac=jacobian,
            bounds=(low, high),
            method="trf",
            x_scale="jac",
            xtol=1e-10,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=500,
        )
        if best is None or result.cost < best.cost:
            best = result
    assert best is not None
    return JointFriction(form, best.x[:-1].copy(), float(best.x[-1]), float(best.cost))
