"""How the paper scenario's metrics depend on the plant step (the step chosen as default).

Runs the paper's three cases at plant steps 1 ms, 0.5, 0.25, 0.125 and 0.0625 ms with the
exact sgn() friction of eq. (18) and with the smooth tanh(q̇/0.01) approximation, and
prints each metric's largest relative change when the step is halved.

    python studies/plant_step.py
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np

from ndob import simulate
from ndob.analysis import compute_metrics
from ndob.scenario import KindSpec, build_case, bundled_scenario, load_scenario

STEPS = (1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5)


def metrics_at(step: float, epsilon: float) -> dict[str, np.ndarray]:
    sc = load_scenario(bundled_scenario("paper_scara"))
    friction, *rest = sc.disturbance
    friction = KindSpec(friction.kind, {**friction.keys, "smooth_epsilon": epsilon})
    sc = replace(
        sc, simulation=replace(sc.simulation, plant_step=step), disturbance=(friction, *rest)
    )
    out = {}
    for name in ("ctc", "dob"):
        case = build_case(sc, name)
        res = simulate(case.plant, case.controller, case.reference, case.settings)
        m = compute_metrics(res)
        out[f"{name}.steady_state"] = np.array(m.steady_state_error)
        out[f"{name}.rms"] = np.array(m.rms_error)
    return out


def main() -> None:
    for epsilon, label in ((0.0, "exact sgn()"), (0.01, "tanh(dq/0.01), an approximation")):
        print(f"\nfriction: {label}")
        runs = [metrics_at(h, epsilon) for h in STEPS]
        for key in runs[0]:
            print(f"  {key}")
            for h, a in zip(STEPS, runs, strict=True):
                print(f"    h = {h * 1e3:7.4f} ms  " + "  ".join(f"{v:.4g}" for v in a[key]))
            for h, a, b in zip(STEPS[1:], runs[:-1], runs[1:], strict=True):
                change = np.max(np.abs(b[key] - a[key]) / np.abs(b[key]))
                print(f"    halving to {h * 1e3:.4f} ms changes it by at most {100 * change:.1f} %")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
