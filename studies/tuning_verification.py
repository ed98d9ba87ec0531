"""The tuning's predictions against the simulated closed loop (docs/tuning.md).

For the paper's SCARA and the Panda, computed torque K_p = 100, K_v = 20 at T = 1 ms,
sensor noise σ_q = 1e-5, σ_q̇ = 2e-3 per joint, and the requirement "estimation delay
≤ 50 ms" (a 0.1 N·m step on every joint, small so that the arm stays near q₀, where the
prediction is linearised), tunes every family and measures the delay (noise
off) and the τ̂ noise (20 s with noise on) in the simulated loop; prints the table.

    python studies/tuning_verification.py [scara] [panda]
"""

from __future__ import annotations

import sys
import time

from ndob.tune import Requirement, setup_for_model, tune
from ndob.tune.verify import markdown, verify

REST = {
    "scara": [0.3, 0.5, 0.05, 0.0],
    "panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
}


def main(robots: list[str]) -> None:
    rows = {}
    for robot in robots:
        start = time.perf_counter()
        setup = setup_for_model(
            robot, 1e-3, kp=100.0, kv=20.0, q0=REST[robot], position_std=1e-5, velocity_std=2e-3
        )
        result = tune(setup, Requirement("delay", 0.05, step=0.1))
        print(result.table(), flush=True)
        rows[robot] = verify(result)
        print(f"{robot}: {time.perf_counter() - start:.0f} s", flush=True)
    print(markdown(rows))


if __name__ == "__main__":
    main(sys.argv[1:] or list(REST))
