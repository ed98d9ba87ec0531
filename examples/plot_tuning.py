"""
Tuning each observer's bandwidth for a required delay
=====================================================

Given the paper's SCARA, a 1 ms control period, computed torque (K_p = 100, K_v = 20) and
its sensors' noise, ``ndob.tune`` recommends for each observer family the bandwidth that
estimates a step disturbance within 50 ms (63 % of the step), and predicts at that
bandwidth the τ̂ noise and the stability margin, from the sampled closed loop
(``docs/tuning.md``). This example runs the tuning, writes the scenario that runs the
recommendations, then simulates each recommendation and compares the measured delay and
τ̂ noise with the prediction.

Runs in about 15 s once its loops are compiled; the first run compiles them, about 100 s.
It compiles five loops, one per family simulated.
"""

# %%
# The tuning
# ----------
# The robot rests at q₀ under computed torque; the sensors add white noise of 1e-5 rad (m)
# to q and 2e-3 rad/s (m/s) to q̇. The requirement is an estimation delay of at most
# 50 ms for a small (0.1 N·m) step on every joint. ``ndob tune --model scara ...`` prints
# the same table.

# sphinx_gallery_thumbnail_number = 2
import tomllib

import matplotlib.pyplot as plt
import numpy as np

from ndob.scenario import validate
from ndob.tune import Requirement, setup_for_model, tune
from ndob.tune.verify import verify

FAMILIES = ("paper", "momentum", "momentum2", "eso", "kalman")

setup = setup_for_model(
    "scara",
    1e-3,
    kp=100.0,
    kv=20.0,
    q0=[0.3, 0.5, 0.05, 0.0],
    position_std=1e-5,
    velocity_std=2e-3,
)
result = tune(setup, Requirement("delay", 0.05, step=0.1), families=FAMILIES)
print(result.table())

# %%
# The scenario
# ------------
# One case per family at its recommended bandwidth; it validates as any scenario file
# does (``ndob run tuned.toml`` runs it).

snippet = result.scenario_toml()
print(snippet)
scenario = validate(tomllib.loads(snippet), "tuned.toml")
print(sorted(scenario.to_dict()["cases"]))

# %%
# The trade-off behind each recommendation
# ----------------------------------------
# Every bandwidth the search scanned, as predicted delay against predicted τ̂ noise (the
# noisiest joint): the recommendation is where each curve crosses 50 ms. At equal delay
# the higher-order error dynamics (second-order momentum, ESO, Kalman) filter the velocity
# noise that the first-order observers pass straight through; below about 10 ms the
# ESO, whose third-order dynamics need the highest bandwidth for a given delay, becomes the
# noisiest.

fig, ax = plt.subplots(figsize=(6.4, 4.2))
for rec in result.recommendations:
    points = [(p.delay, p.worst_noise) for p in rec.scanned if p.stable and p.delay < 2.0]
    delay, noise = np.array(points).T
    (line,) = ax.loglog(delay * 1e3, noise, label=rec.family.kind)
    ax.plot(rec.prediction.delay * 1e3, rec.prediction.worst_noise, "o", color=line.get_color())
ax.axvline(50.0, color="0.5", linestyle="--", linewidth=1)
ax.set_xlabel("predicted estimation delay (ms)")
ax.set_ylabel("predicted τ̂ noise σ (N·m, noisiest joint)")
ax.legend()
fig.tight_layout()

# %%
# Predicted against measured
# --------------------------
# Each recommendation simulated twice in the compiled loop: noise off with the step at
# 0.1 s (the delay: the same interpolated 63 % crossing), and 8 s with the noise on and no
# disturbance (the τ̂ noise: the standard deviation of τ̂ − τ_d after 0.5 s).

checks = verify(result, delay_duration=0.3, noise_duration=8.0)
names = [c.family for c in checks]
x = np.arange(len(names))
fig, (left, right) = plt.subplots(1, 2, figsize=(9.0, 3.8))
left.bar(x - 0.2, [c.predicted_delay * 1e3 for c in checks], 0.4, label="predicted")
left.bar(x + 0.2, [c.measured_delay * 1e3 for c in checks], 0.4, label="measured")
left.set_ylabel("estimation delay, slowest joint (ms)")
right.bar(x - 0.2, [c.predicted_noise for c in checks], 0.4, label="predicted")
right.bar(x + 0.2, [c.measured_noise for c in checks], 0.4, label="measured")
right.set_ylabel("τ̂ noise σ, noisiest joint (N·m)")
for axis in (left, right):
    axis.set_xticks(x, names, rotation=30)
    axis.legend(loc="lower right")
fig.tight_layout()

for c in checks:
    print(
        f"{c.family:>10}: delay {c.predicted_delay * 1e3:.2f} / {c.measured_delay * 1e3:.2f} ms, "
        f"noise {c.predicted_noise:.4g} / {c.measured_noise:.4g} "
        f"(largest errors {100 * c.delay_error:.1f} % / {100 * c.noise_error:.1f} %)"
    )
