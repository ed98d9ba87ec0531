"""The flat encoding of one closed loop, shared by the packer and the loop skeleton.

A loop is one int64 array `ints` and one float64 array `floats`. `ints` starts with the
header below, then one descriptor of `DESCRIPTOR` ints per component slot (in the order of
the loop's structure, `ndob.engine.spec.Structure.slots`), then the components' own ints.

| header slot    | meaning                                                           |
|----------------|-------------------------------------------------------------------|
| `H_N`          | number of joints n                                                |
| `H_STEPS`      | number of control periods N (the loop records N + 1 instants)    |
| `H_NBREAK`, `H_FBREAK` | number and float offset of the plant's breakpoints       |
| `H_FSET`       | float offset of (control period T, plant step h, state bound)     |
| `H_MIN_STRETCH`| shortest plateau for the steady-state error (`MIN_STRETCH_SAMPLES`)|
| `H_NZ`         | disturbance states (integrated with the plant: x = (q, q̇, z))    |
| `H_NXO`, `H_NXS` | observer states; stage states                                   |
| `H_NR`         | random numbers per control instant (all stages)                   |
| `H_NWS`        | workspace floats (all components)                                 |
| `H_EXACT`      | 1 when the controller's model equals the plant's                  |
| `H_OBS_COMMANDED` | 1 when the observer is fed the commanded torque (before the command stages), 0 the applied one |

A descriptor: float offset and length, int offset and length, workspace offset and
length, state offset and length (in its role's state array), randoms offset and length.

Everything here is a module-level integer, so numba freezes it into the kernels.
"""

from __future__ import annotations

from ndob.analysis.metrics import METRIC_NAMES

H_N = 0
H_STEPS = 1
H_NBREAK = 2
H_FBREAK = 3
H_FSET = 4
H_MIN_STRETCH = 5
H_NZ = 6
H_NXO = 7
H_NXS = 8
H_NR = 9
H_NWS = 10
H_EXACT = 11
H_OBS_COMMANDED = 12
HEADER = 13

S_PERIOD = 0
S_STEP = 1
S_BOUND = 2

D_F = 0
D_FN = 1
D_I = 2
D_IN = 3
D_W = 4
D_WN = 5
D_X = 6
D_XN = 7
D_R = 8
D_RN = 9
DESCRIPTOR = 10

# Rows of the per-run vector array `V` (n each).
V_DQ_PREV = 0  # the previous measured velocity (backward difference)
V_TAU = 1  # the torque applied over [t_k, t_k+1)
V_HAT = 2  # τ̂_d
V_TAUD = 3  # the recorded τ_d
V_DIST = 4  # τ_d at the current RK4 stage
V_BIAS = 5  # the plant's C q̇ + G at the current stage
V_T1 = 6  # scratch
V_T2 = 7
V_TCMD = 8  # the torque commanded at t_k (law − τ̂_d), before the command stages
N_V = 9

# Rows of the recorded series (same order as `ndob.results.SERIES`).
RECORDED = ("q", "dq", "q_d", "dq_d", "tau", "tau_d", "tau_hat")

# Divergence codes.
OK = 0
BAD_Q = 1
BAD_DQ = 2
BAD_STATE = 3

METRICS = METRIC_NAMES
N_METRICS = len(METRICS)
