"""
Observers compared at equal bandwidth
=====================================

Each observer family ndob ships maps one **estimation bandwidth** ω (rad/s) to its own
gains (``from_bandwidth``; the mappings are in ``docs/observers.md``), so "the same
bandwidth" is one number for all of them. This example runs a small ``ndob compare``
design from Python on the paper's SCARA: six observers at ω = 20 rad/s under a torque
step, a 1 Hz sinusoidal torque and no disturbance, with and without sensor noise, over
paired seeds; then each observer's trade-off between estimation delay and noise
amplification over a range of bandwidths.

Runs in about 13 s once its loops are compiled; the first run compiles them, about 150 s.
"""

# %%
# The design
# ----------
# A comparison is a scenario with a ``[compare]`` section (``scenarios/compare_scara.toml``
# is the full one: ten observers, two laws, eight cases). Here it is written inline, kept
# small: 4 s runs, two seeds. ``ndob compare FILE.toml`` runs the same file from the
# command line.

# sphinx_gallery_thumbnail_number = 2
import tempfile
import tomllib

import matplotlib.pyplot as plt
import numpy as np

from ndob.compare import parse_design, run_compare
from ndob.compare.report import summarize, tradeoff
from ndob.scenario import validate

SCENARIO = """
[scenario]
name = "gallery_equal_bandwidth"

[simulation]
duration = 4.0
control_period = 1e-3
plant_step = 5e-4

[noise]                  # the sensor noise of noise level 1.0
position_std = 1e-5      # rad (m for joint 3)
velocity_std = 2e-3      # rad/s (m/s)

[plant]
model = "scara"

[controller]
model = "scara"
law = "computed_torque"
kp = 100.0
kv = 20.0

[reference]
kind = "sinusoid"
amplitude = [0.4, 0.4, 0.05, 0.4]
frequency = [0.25, 0.3, 0.2, 0.35]

[cases.dob]
observer = "paper"

[compare]
observers = ["none", "paper", "momentum", "momentum2", "eso", "kalman"]
bandwidth = 20.0
noise_levels = [0.0, 1.0]
seeds = 2
tradeoff_bandwidths = [5.0, 10.0, 20.0, 40.0, 80.0]
delay_case = "step"      # the estimation delay is measured on this case, without noise
noise_case = "quiet"     # the noise amplification on this one, with noise
settle = 0.5

[compare.cases.quiet]
label = "no disturbance"
terms = []

[compare.cases.step]
label = "torque step at 2 s"
terms = [{ kind = "step", time = 2.0, before = 0.0, after = [4.0, 2.0, 5.0, 0.3] }]

[compare.cases.sine_1hz]
label = "sinusoidal torque, 1 Hz"
terms = [{ kind = "sinusoid", amplitude = [3.0, 1.5, 4.0, 0.2], frequency = 1.0 }]
"""

scenario = validate(tomllib.loads(SCENARIO), "gallery_equal_bandwidth.toml")
design = parse_design(scenario)
print(len(design.methods), "methods,", len(design.samples()), "samples")

# %%
# Run it
# ------
# ``run_compare`` writes its results as Parquet parts into a folder (an interrupted run
# resumes there); a temporary folder will do here. ``workers=1`` runs in this process;
# the default uses every core, and ``executor="dask"`` a Dask cluster.

with tempfile.TemporaryDirectory() as out:
    table = run_compare(scenario, out, workers=1, quiet=True)
print(
    len(table),
    "runs;",
    int(table["diverged"].sum()),
    "diverged; paths:",
    sorted(set(table["path"])),
)

summary = summarize(table, design)
curves = tradeoff(table, design)

# %%
# Estimation error per case
# -------------------------
# Root-mean-square error of τ̂_d against the true τ_d (after 0.5 s, over joints), with
# the 95 % confidence interval over the seeds. With noise the spread of τ̂ grows, most for
# the first-order observers (the paper's, momentum).

cases = ["step", "sine_1hz", "quiet"]
observers = [m.observer for m in design.methods]
fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
width = 0.8 / len(observers)
for ax, noise in zip(axes, design.noise_levels, strict=True):
    part = summary[summary["noise"] == noise]
    for i, observer in enumerate(observers):
        rows = part[part["observer"] == observer].set_index("disturbance").loc[cases]
        ax.bar(
            np.arange(len(cases)) + (i - (len(observers) - 1) / 2) * width,
            rows["estimation_rmse_mean"],
            width,
            yerr=rows["estimation_rmse_ci95"],
            label=observer,
        )
    ax.set_xticks(np.arange(len(cases)), [design.case(c).label for c in cases], fontsize=8)
    ax.set_title("sensor noise on" if noise else "no sensor noise")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y", which="both")
axes[0].set_ylabel("τ̂ RMSE, RMS over joints [N·m | N]")
handles, labels = axes[0].get_legend_handles_labels()
fig.legend(handles, labels, loc="lower center", ncol=len(observers), fontsize=8)
fig.suptitle("SCARA, every observer at ω = 20 rad/s, computed torque")
fig.tight_layout(rect=(0, 0.07, 1, 1))

# %%
# The numbers behind the bars, and the tracking error each observer gives computed torque:

with_noise = summary[summary["noise"] == 1.0].pivot(
    index="observer", columns="disturbance", values="estimation_rmse_mean"
)
print("τ̂ RMSE with sensor noise [N·m | N]:")
print(with_noise.loc[observers, cases].round(3).to_string())
tracking = summary[(summary["noise"] == 1.0) & (summary["disturbance"] == "sine_1hz")]
print("\ntracking RMS under the 1 Hz torque, with noise [rad | m]:")
print(tracking.set_index("observer")["tracking_rms_mean"].loc[observers].to_string())

# %%
# Delay against noise amplification
# ---------------------------------
# At each bandwidth: the time τ̂ takes to cover 90 % of the torque step (no noise), and
# the spread of τ̂ with noise and no disturbance. A higher-order error dynamics (second-order
# momentum, ESO) filters noise far better at the price of a longer delay; the closed form
# for a first-order observer is ln 10 / ω.

fig, ax = plt.subplots(figsize=(7, 4.5))
for observer in observers:
    if observer == "none":
        continue
    curve = curves[curves["observer"] == observer].sort_values("bandwidth")
    ax.loglog(curve["estimation_delay"], curve["noise_amplification"], marker="o", label=observer)
    last = curve.iloc[-1]
    ax.annotate(
        f"{last['bandwidth']:g}",
        (last["estimation_delay"], last["noise_amplification"]),
        fontsize=7,
        xytext=(3, 3),
        textcoords="offset points",
    )
ax.set_xlabel("estimation delay to 90 % of a step [s]")
ax.set_ylabel("τ̂ spread with sensor noise, no disturbance [N·m | N]")
ax.set_title("Trade-off over ω = 5 ... 80 rad/s (labels: the largest ω)")
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=8)
fig.tight_layout()

print(curves.pivot(index="observer", columns="bandwidth", values="estimation_delay").round(3))
plt.show()
