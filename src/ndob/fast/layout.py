"""The flat encoding ("spec") shared by the Python lowering and the compiled kernels.

A closed loop is lowered to one `int64` array `ints` and one `float64` array `floats`.
`ints` starts with a fixed header; every component is a small block whose first entries
say what it is and where its numbers start in `floats`:

| header slot   | meaning                                                       |
|---------------|---------------------------------------------------------------|
| `H_N`         | number of joints n                                            |
| `H_STEPS`     | number of control periods N (the loop records N + 1 instants) |
| `H_NOISY`     | 1 when sensor noise is on                                     |
| `H_EXACT`     | 1 when the controller's model equals the plant's              |
| `H_LIMITED`   | 1 when the commanded torque is saturated                      |
| `H_PLANT` … `H_OBS` | int offsets of the component blocks below               |
| `H_NBREAK`, `H_FBREAK` | number and float offset of the plant's breakpoints   |
| `H_FSET`      | float offset of [T, plant step, state bound, limit(n), σ_q(n), σ_q̇(n)] |
| `H_MIN_STRETCH` | shortest plateau for the steady-state error (`MIN_STRETCH_SAMPLES`) |

| block        | ints                                   | floats                                  |
|--------------|----------------------------------------|-----------------------------------------|
| model        | kind, float offset, Coriolis form      | SCARA: p1..p5, a1, a2, g; planar: in-plane flag, g, I(n), l(n), μ(n), W(n²) |
| disturbance  | count, then (kind, float offset, m) per term | per term, see `ndob.fast.lower`    |
| reference    | kind, float offset                     | per kind, see `ndob.fast.lower`         |
| law          | kind, float offset                     | K_p (n²), K_v (n²), row-major           |
| observer     | kind, float offset, coupling sign (±1) | paper: α, γ; acceleration / momentum: gain (n²) |

Everything here is a plain module-level integer, so numba freezes it into the kernels.
"""

from __future__ import annotations

from ndob.analysis.metrics import METRIC_NAMES

# Header slots of `ints`.
H_N = 0
H_STEPS = 1
H_NOISY = 2
H_EXACT = 3
H_LIMITED = 4
H_PLANT = 5
H_LAW_MODEL = 6
H_OBS_MODEL = 7
H_DIST = 8
H_REF = 9
H_LAW = 10
H_OBS = 11
H_NBREAK = 12
H_FBREAK = 13
H_FSET = 14
H_MIN_STRETCH = 15
HEADER = 16

# Offsets inside the settings floats (after H_FSET).
S_PERIOD = 0
S_STEP = 1
S_BOUND = 2
S_VECTORS = 3  # then torque limit (n), position noise std (n), velocity noise std (n)

# Model kinds and Coriolis forms.
MODEL_SCARA = 1
MODEL_PLANAR = 2
CORIOLIS_CHRISTOFFEL = 0
CORIOLIS_PRINTED = 1

# Disturbance term kinds.
DIST_FRICTION = 1
DIST_WRENCH = 2
DIST_CONSTANT = 3
DIST_STEP = 4
DIST_SINUSOID = 5

# Reference kinds.
REF_SQUARE = 1
REF_STEP = 2
REF_SINUSOID = 3
REF_QUINTIC = 4

# Control-law kinds.
LAW_COMPUTED_TORQUE = 1
LAW_PD_GRAVITY = 2

# Observer kinds.
OBS_NONE = 0
OBS_PAPER = 1
OBS_ACCELERATION = 2
OBS_MOMENTUM = 3

# The per-run workspace `w`, one float64 array (`kernel_models.workspace`):
#
#     vectors (N_VEC × n) | matrices (N_MAT × n², row-major) | RK4 stages (N_STAGE × 2n) | J (6 × n)
#
# Kernels address it by offsets (`kernel_models.vec`, `mat`, `stage`, `jac`), never by
# views: a numpy view inside a kernel costs an atomic reference-count pair.
V_Q = 0  # true plant state; V_Q and V_DQ are adjacent, so x = (q, q̇) is w[0:2n]
V_DQ = 1
V_QM = 2  # measured
V_DQM = 3
V_DQ_PREV = 4
V_DDQ = 5  # backward-difference acceleration estimate
V_QD = 6  # reference
V_DQD = 7
V_DDQD = 8
V_TAU = 9  # commanded (saturated) torque
V_HAT = 10  # τ̂_d
V_TAUD = 11  # recorded τ_d
V_STATE = 12  # observer state x_k
V_DSTATE = 13  # observer derivative
V_T1 = 14  # scratch
V_T2 = 15
V_T3 = 16
V_T4 = 17
N_VEC = 18

M_A = 0
M_B = 1
N_MAT = 2

X_K1 = 0
X_K2 = 1
X_K3 = 2
X_K4 = 3
X_TMP = 4
N_STAGE = 5


def workspace_size(n: int) -> int:
    """Entries of the workspace for n joints (the same as `kernel_models.workspace`)."""
    return N_VEC * n + N_MAT * n * n + N_STAGE * 2 * n + 6 * n


# Rows of the recorded series (same order as `ndob.results.SERIES`).
RECORDED = ("q", "dq", "q_d", "dq_d", "tau", "tau_d", "tau_hat")

# Divergence codes returned by the kernels.
OK = 0
BAD_Q = 1
BAD_DQ = 2
BAD_STATE = 3

# Metric rows of the batch kernel's output (samples × N_METRICS × n).
METRICS = METRIC_NAMES
N_METRICS = len(METRICS)
