"""The observers' own sampled recursions: refuse a control period at which they are unstable.

An observer discretised by forward Euler is stable in continuous time for any positive gain
but not at every period. On one joint of constant inertia with the model exact, each
family's estimation error follows a linear recursion of its own, whatever the law does
(derived in each class's docs), so the check is a condition on the gains and T alone:

- first order, ṙ = K (τ_d − r) (`MomentumObserver`, `AccelerationObserver`): the error obeys
  e_{k+1} = (I − T K) e_k, and for an SPD K that is stable iff T λ_max(K) < 2;
- second order (`SecondOrderMomentumObserver`, the linear part of `SuperTwistingObserver`):
  per joint (e, w)_{k+1} = [[1 − T k₃, T], [−T k₄, 1]] (e, w)_k, characteristic polynomial
  z² + a₁ z + a₀, a₁ = T k₃ − 2, a₀ = 1 − T k₃ + T² k₄; by Jury's test (for a second-order
  polynomial: |a₀| < 1, 1 + a₁ + a₀ > 0, 1 − a₁ + a₀ > 0) stable iff
  T k₄ < k₃, T k₃ − T² k₄ < 2 and 4 − 2 T k₃ + T² k₄ > 0 (1 + a₁ + a₀ = T² k₄ > 0 always).
  At k₃ = 2ω, k₄ = ω² this is ωT < 2.

A gain so large that the products are not finite floats is refused the same way: its state
would be NaN at the first step.
"""

from __future__ import annotations

import math

import numpy as np

from ndob._validate import FloatArray
from ndob.errors import UnstableSampledLoop

_RUN_ANYWAY = "simulate(..., unstable='run') runs it anyway"


def refuse_first_order(gain: FloatArray, period: float, what: str, key: str) -> None:
    """An `UnstableSampledLoop` unless T λ_max(K) < 2 for the SPD gain K = `gain` (module
    docs); `key` names the gain as a user sets it."""
    with np.errstate(all="ignore"):
        largest = float(np.linalg.eigvalsh(gain).max()) if np.all(np.isfinite(gain)) else math.inf
        product = largest * period
    if math.isfinite(product) and product < 2.0:
        return
    raise UnstableSampledLoop(
        f"the {what}'s forward-Euler update is unstable at control period {period:g} s: on a "
        f"joint of constant inertia its estimate error obeys e_(k+1) = (I − T K) e_k, and "
        f"T λ_max(K) = {product:.3g} ≥ 2 with K = {key}; lower {key} below 2/T = "
        f"{2.0 / period:.4g} 1/s or shorten the control period ({_RUN_ANYWAY})"
    )


def second_order_stable(k3: float, k4: float, period: float) -> bool:
    """Jury's conditions for the second-order error recursion (module docs)."""
    t = period
    with np.errstate(all="ignore"):
        terms = (t * k4, k3, t * k3 - t * t * k4, 4.0 - 2.0 * t * k3 + t * t * k4)
    if not all(math.isfinite(v) for v in terms):
        return False
    return terms[0] < terms[1] and terms[2] < 2.0 and terms[3] > 0.0


def refuse_second_order(
    k3: FloatArray, k4: FloatArray, period: float, what: str, keys: tuple[str, str]
) -> None:
    """An `UnstableSampledLoop` naming the first joint whose linear gains (k₃, k₄) make the
    second-order error recursion unstable at T (module docs); joints with k₃ = k₄ = 0 (no
    linear part) are not checked."""
    for j, (a, b) in enumerate(zip(k3, k4, strict=True)):
        if a == 0.0 and b == 0.0:
            continue
        if not second_order_stable(float(a), float(b), period):
            raise UnstableSampledLoop(
                f"the {what}'s forward-Euler update is unstable at control period {period:g} s "
                f"on joint {j}: with {keys[0]} = {a:.4g}, {keys[1]} = {b:.4g} its error recursion "
                f"needs T {keys[1]} < {keys[0]}, T {keys[0]} − T² {keys[1]} < 2 and "
                f"4 − 2T {keys[0]} + T² {keys[1]} > 0 (at {keys[0]} = 2ω, {keys[1]} = ω²: "
                f"ω < 2/T = {2.0 / period:.4g} rad/s); lower the gains or the bandwidth, or "
                f"shorten the control period ({_RUN_ANYWAY}, and so does check_sampled=False)"
            )
