"""Fixed-step integrators for the plant (the sampled-data loop's inner loop)."""

from __future__ import annotations

import math
from collections.abc import Callable

from ndob._validate import FloatArray

Derivative = Callable[[float, FloatArray], FloatArray]


def rk4_step(f: Derivative, t: float, x: FloatArray, h: float) -> FloatArray:
    """One classical fourth-order Runge–Kutta step of ẋ = f(t, x); local error O(h⁵)."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + (0.5 * h) * k1)
    k3 = f(t + 0.5 * h, x + (0.5 * h) * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_interval(f: Derivative, t0: float, t1: float, x: FloatArray, max_step: float) -> FloatArray:
    """Integrate from t0 to t1 with equal RK4 steps no longer than `max_step`."""
    span = t1 - t0
    count = max(1, math.ceil(span / max_step - 1e-9))
    h = span / count
    for i in range(count):
        x = rk4_step(f, t0 + i * h, x, h)
    return x
