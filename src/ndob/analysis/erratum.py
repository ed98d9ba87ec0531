"""The sign erratum of eqs. (10)–(11) on one joint, in closed form (NOTES.md §1).

For one joint of inertia m under computed torque with the paper's observer and a constant
disturbance, the error state x = (Δq, Δq̇, Δτ_d) obeys ẋ = A x with

    Δq̈   = −K_p Δq − K_v Δq̇ − Δτ_d / m                               (10), corrected sign
    Δτ̇_d = −(α/m) Δτ_d − (c/m) (Δq̇ + γ Δq)

where c = −1 is the corrected coupling sign and c = +1 the sign printed in (11).
"""

from __future__ import annotations

import numpy as np

from ndob._validate import FloatArray


def one_joint_matrix(
    inertia: float, kp: float, kv: float, alpha: float, gamma: float, printed: bool
) -> FloatArray:
    """The 3×3 closed-loop matrix A above."""
    c = 1.0 if printed else -1.0
    m = inertia
    return np.array(
        [
            [0.0, 1.0, 0.0],
            [-kp, -kv, -1.0 / m],
            [-c * gamma / m, -c / m, -alpha / m],
        ]
    )


def one_joint_spectral_abscissa(
    inertia: float, kp: float, kv: float, alpha: float, gamma: float, printed: bool
) -> float:
    """max Re λ(A): positive means the one-joint loop is unstable."""
    return float(
        np.linalg.eigvals(one_joint_matrix(inertia, kp, kv, alpha, gamma, printed)).real.max()
    )
