"""The compiled runs: `run_loop` (one loop, recorded and/or metrics) and `run_many` (a prange).

One function serves both the single run and the Monte Carlo so that the whole loop is
compiled (and optimised by LLVM) once. A single run records every series; a batch sample
keeps nothing of its time series: only O(n) sums and, for the steady-state error, the
plateau windows of its reference. The metrics are those of
`ndob.analysis.metrics` over the recorded instants k = 0..K−1 (K = N + 1, or fewer when the
run diverged, as for `compute_metrics(exc.partial)`):

    rms_error_j = √(Σ_k Δq_kj² / K),   max_error_j = max_k |Δq_kj|,
    disturbance_rms_error_j = √(Σ_k (τ_d − τ̂_d)_kj² / K),   control_effort_j = √(Σ_k τ_kj² / K),
    steady_state_error_j = mean over plateaus [a, b) of the mean |Δq_kj| for k in
        [b − max(1, ⌊(b − a)/4⌋), b),

a plateau being a stretch of at least `MIN_STRETCH_SAMPLES` instants (passed in the spec,
so that the cached kernel follows `ndob.analysis.metrics`) with unchanged q_d and
q̇_d = 0. The reference does not depend on the state, so `scan_plateaus` finds the windows
in a first pass over it; a diverged run is run again with the windows of its truncated
reference (a last plateau cut short by the divergence ends where the record ends).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ndob.fast._borrow import borrow
from ndob.fast._jit import entry, helper, parallel_entry
from ndob.fast.kernel_loop import control_instant, finish_instant
from ndob.fast.kernel_models import copy, fill, vec, workspace
from ndob.fast.kernel_terms import reference
from ndob.fast.layout import (
    H_FSET,
    H_MIN_STRETCH,
    H_N,
    H_STEPS,
    N_METRICS,
    OK,
    S_PERIOD,
    V_DQ,
    V_DQD,
    V_HAT,
    V_Q,
    V_QD,
    V_TAU,
    V_TAUD,
)


@helper
def scan_plateaus(ints, floats, count, starts, ends, counts, store, record, available):  # type: ignore[no-untyped-def]
    """counts[j] ← number of steady-state windows of joint j in the first `count` instants.

    With `store`, also starts[j, i], ends[j, i] ← window i of joint j (the constant
    stretches of `ndob.analysis.metrics.constant_stretches`, then their last quarter).
    The reference is evaluated, or, when the first `available` instants of `record` cover
    the `count`, read from its rows q_d, q̇_d (the same values: the loop records what
    `reference` wrote).
    """
    recorded = available >= count
    n = ints[H_N]
    period = floats[ints[H_FSET] + S_PERIOD]
    w = workspace(n)
    pos, vel = vec(n, V_QD), vec(n, V_DQD)
    prev = np.zeros(n)
    begin = np.zeros(n, dtype=np.int64)
    for j in range(n):
        begin[j] = -1
        counts[j] = 0
    for k in range(count + 1):
        if k < count and not recorded:
            reference(ints, floats, w, k * period)
        if k < count and recorded:
            for j in range(n):
                w[pos + j] = record[2, k, j]
                w[vel + j] = record[3, k, j]
        for j in range(n):
            if k < count:
                step = 0.0 if k == 0 else w[pos + j] - prev[j]
                new = k == 0 or step != 0.0
                still = (k == 0 or step == 0.0) and w[vel + j] == 0.0
                holding = still or (new and w[vel + j] == 0.0)
                close = begin[j] >= 0 and (not holding or new)
            else:
                holding, close = False, begin[j] >= 0
            if close:
                a, b = begin[j], k
                if b - a >= ints[H_MIN_STRETCH]:
                    if store:
                        starts[j, counts[j]] = b - max(1, (b - a) // 4)
                        ends[j, counts[j]] = b
                    counts[j] += 1
                begin[j] = -1
            if k < count and begin[j] < 0 and holding:
                begin[j] = k
            if k < count:
                prev[j] = w[pos + j]


@helper
def _windows(ints, floats, count, record, available):  # type: ignore[no-untyped-def]
    # One pass: windows come from disjoint stretches of at least H_MIN_STRETCH instants,
    # so a joint has at most count // H_MIN_STRETCH + 1 of them.
    n = ints[H_N]
    counts = np.zeros(n, dtype=np.int64)
    width = count // max(1, ints[H_MIN_STRETCH]) + 1
    starts = np.zeros((n, width), dtype=np.int64)
    ends = np.zeros((n, width), dtype=np.int64)
    scan_plateaus(ints, floats, count, starts, ends, counts, True, record, available)
    return starts, ends, counts


@entry
def run_loop(ints, floats, q0, dq0, noise, record, out, workspace_array):  # type: ignore[no-untyped-def]
    """One loop: record[r, k, :] for the series of `layout.RECORDED` (unless `record` has no
    instants) and out[m, j] for the metrics of `layout.METRICS`.

    `workspace_array` has `layout.workspace_size(n)` entries; the caller owns it (and every
    other argument) for the whole call, which is what lets the loop `borrow` them.

    Returns (count, code, joint, value): the number of recorded instants and, when the run
    diverged, which variable failed (`layout.BAD_*`), at which joint, with what value. When
    not recording, a diverged run is run a second time with the plateau windows of its
    truncated reference, so the metrics are those of the partial result. When recording,
    the steady-state error is summed after the loop from the record (the windows from its
    q_d, q̇_d rows instead of a second pass of `reference`), in the same order as the loop.
    """
    ints, floats, noise, w = borrow(ints), borrow(floats), borrow(noise), borrow(workspace_array)
    n = ints[H_N]
    steps = ints[H_STEPS]
    recording = record.shape[1] > 0
    fill(w, 0, w.shape[0], 0.0)
    sums = np.zeros((N_METRICS, n))  # Σ Δq², max |Δq|, Σ of window means, Σ Δτ², Σ τ²
    window_sum = np.zeros(n)
    cursor = np.zeros(n, dtype=np.int64)
    rows = (V_Q, V_DQ, V_QD, V_DQD, V_TAU, V_TAUD, V_HAT)
    q, qd, tau, taud, hat = vec(n, V_Q), vec(n, V_QD), vec(n, V_TAU), vec(n, V_TAUD), vec(n, V_HAT)
    recorded, code, joint, value = steps + 1, OK, 0, 0.0
    for attempt in range(2):
        # A recorded run finds its windows afterwards, from the record (see below).
        starts, ends, counts = _windows(ints, floats, 0 if recording else recorded, record, 0)
        copy(q0, 0, w, q, n)
        copy(dq0, 0, w, vec(n, V_DQ), n)
        for j in range(n):
            for m in range(N_METRICS):
                sums[m, j] = 0.0
            window_sum[j] = 0.0
            cursor[j] = 0
        for k in range(steps + 1):
            control_instant(ints, floats, k, noise, w)
            if recording:
                for r in range(7):
                    for j in range(n):
                        record[r, k, j] = w[rows[r] * n + j]
            for j in range(n):
                e = w[qd + j] - w[q + j]
                sums[0, j] += e * e
                if abs(e) > sums[1, j] or math.isnan(e):
                    sums[1, j] = abs(e)
                d = w[taud + j] - w[hat + j]
                sums[3, j] += d * d
                sums[4, j] += w[tau + j] * w[tau + j]
                i = cursor[j]
                if i < counts[j] and starts[j, i] <= k < ends[j, i]:
                    window_sum[j] += abs(e)
                    if k == ends[j, i] - 1:
                        sums[2, j] += window_sum[j] / (ends[j, i] - starts[j, i])
                        window_sum[j] = 0.0
                        cursor[j] += 1
            if k == steps:
                break
            code, joint, value = finish_instant(ints, floats, k, w)
            if code != OK:
                recorded = k + 1
                break
        if code == OK or recording or attempt == 1:
            break
    if recording:
        # The steady-state sums the loop above would have made with the windows of all
        # N + 1 instants: the same |Δq| in the same order, from the record. A diverged run
        # evaluates the reference for the windows past its record, which are not summed.
        starts, ends, counts = _windows(ints, floats, steps + 1, record, recorded)
        for j in range(n):
            for i in range(counts[j]):
                if ends[j, i] > recorded:
                    break
                window = 0.0
                for k in range(starts[j, i], ends[j, i]):
                    window += abs(record[2, k, j] - record[0, k, j])
                sums[2, j] += window / (ends[j, i] - starts[j, i])
    for j in range(n):
        out[0, j] = math.sqrt(sums[0, j] / recorded)
        out[1, j] = sums[1, j]
        out[2, j] = sums[2, j] / counts[j] if counts[j] > 0 else np.nan
        out[3, j] = math.sqrt(sums[3, j] / recorded)
        out[4, j] = math.sqrt(sums[4, j] / recorded)
    return recorded, code, joint, value


@parallel_entry
def run_many(ints, floats, q0, dq0, noise, record, metrics, status, values, size):  # type: ignore[no-untyped-def]
    """Samples s in parallel: metrics[s] (N_METRICS × n), status[s] = (count, code, joint).

    `record` is an empty (7, 0, n) array: a batch records nothing; `size` is the
    workspace size.
    """
    for s in prange(ints.shape[0]):
        w = np.zeros(size)
        count, code, joint, value = run_loop(
            ints[s], floats[s], q0[s], dq0[s], noise[s], record, metrics[s], w
        )
        status[s, 0] = count
        status[s, 1] = code
        status[s, 2] = joint
        values[s] = value
