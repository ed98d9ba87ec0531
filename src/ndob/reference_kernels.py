"""Kernels of the references of `ndob.references`: rows q_d, q̇_d, q̈_d of `out` (3, n)."""

from __future__ import annotations

import math

import numpy as np

from ndob.engine.jit import kernel

TWO_PI = 2.0 * math.pi


@kernel
def floor_mod(t, period):  # type: ignore[no-untyped-def]
    """t mod period in [0, period) for period > 0: numpy.mod's value, to the last bit.

    For 0 ≤ t < 2 period that value is t or t − period, and the subtraction is exact
    (Sterbenz: period ≤ t ≤ 2 period), so the slow `fmod` call is needed only beyond.
    """
    if 0.0 <= t < period:
        return t + 0.0  # −0.0 → +0.0, as numpy.mod gives; any other t unchanged
    if period <= t < 2.0 * period:
        return t - period
    phase = np.fmod(t, period)
    if phase < 0.0:
        phase += period
    return phase


@kernel
def square(f, i, ws, t, out):  # type: ignore[no-untyped-def]
    """q_d = offset ± amplitude, + for the first half period; f = (amplitude, period, offset).

    A phase within 1e-12 periods of an edge counts as past it (right-continuous at t = kT/2).
    """
    n = out.shape[1]
    for j in range(n):
        period = f[n + j]
        phase = floor_mod(t, period)
        first = phase < 0.5 * period - 1e-12 * period
        first = first or abs(phase - period) <= 1e-12 * period
        sign = 1.0 if first else -1.0
        out[0, j] = f[2 * n + j] + sign * f[j]
        out[1, j] = 0.0
        out[2, j] = 0.0


@kernel
def step(f, i, ws, t, out):  # type: ignore[no-untyped-def]
    """q_d = initial for t < time, final for t ≥ time; f = (initial, final, time)."""
    n = out.shape[1]
    for j in range(n):
        out[0, j] = f[n + j] if t >= f[2 * n + j] else f[j]
        out[1, j] = 0.0
        out[2, j] = 0.0


@kernel
def sinusoid(f, i, ws, t, out):  # type: ignore[no-untyped-def]
    """q_d = offset + a sin(ω t + φ), ω = 2π ν; f = (a, ν, φ, offset)."""
    n = out.shape[1]
    for j in range(n):
        omega = TWO_PI * f[n + j]
        arg = omega * t + f[2 * n + j]
        amp = f[j]
        out[0, j] = f[3 * n + j] + amp * math.sin(arg)
        out[1, j] = amp * omega * math.cos(arg)
        out[2, j] = -amp * omega * omega * math.sin(arg)


@kernel
def quintic(f, i, ws, t, out):  # type: ignore[no-untyped-def]
    """start + s(τ) (goal − start), s = 10τ³ − 15τ⁴ + 6τ⁵; f = (start, goal, t_start, T)."""
    n = out.shape[1]
    t_start, duration = f[2 * n], f[2 * n + 1]
    tau = min(max((t - t_start) / duration, 0.0), 1.0)
    s = tau**3.0 * (10.0 - 15.0 * tau + 6.0 * tau**2.0)
    ds = 30.0 * tau**2.0 * (1.0 - tau) ** 2.0 / duration
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration**2.0
    for j in range(n):
        delta = f[n + j] - f[j]
        out[0, j] = f[j] + s * delta
        out[1, j] = ds * delta
        out[2, j] = dds * delta


@kernel
def fourier(f, i, ws, t, out):  # type: ignore[no-untyped-def]
    """A finite Fourier series of N = i[0] harmonics of ω_f = f[0] (rad/s) per joint:

        q_d = q₀ + Σ_l (a_l sin(l ω_f t) − b_l cos(l ω_f t)) / (l ω_f),
        q̇_d = Σ_l a_l cos(l ω_f t) + b_l sin(l ω_f t),
        q̈_d = Σ_l l ω_f (b_l cos(l ω_f t) − a_l sin(l ω_f t));

    f = (ω_f, a (n × N, row-major), b (n × N), q₀ (n)).
    """
    n = out.shape[1]
    harmonics = i[0]
    omega = f[0]
    for j in range(n):
        pos = f[1 + 2 * n * harmonics + j]
        vel = 0.0
        acc = 0.0
        for m in range(harmonics):
            wl = omega * (m + 1)
            s = math.sin(wl * t)
            c = math.cos(wl * t)
            a = f[1 + j * harmonics + m]
            b = f[1 + n * harmonics + j * harmonics + m]
            pos += (a * s - b * c) / wl
            vel += a * c + b * s
            acc += wl * (b * c - a * s)
        out[0, j] = pos
        out[1, j] = vel
        out[2, j] = acc
