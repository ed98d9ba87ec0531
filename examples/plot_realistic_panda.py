"""
A realistic Panda: libfranka's command path, LuGre friction, a collision
========================================================================

A simulated robot that behaves like the one on the bench: the Franka Panda with what its
controller really sees and commands. An 18-bit encoder whose position is differentiated
and low-passed at 100 Hz for the velocity; libfranka's command path (a 100 Hz low-pass, a
1000 N·m/s rate limit, the 87/12 N·m torque limits) with 0.1 % lost command packets;
LuGre friction with bristle dynamics on every joint; and a 40 N, 20 ms push at the tool at
1.5 s. This example runs the bundled ``panda_realistic`` scenario with no observer, the
paper's observer and the momentum observer, and detects the collision on each τ̂.

Runs in about 6 s once its loops are compiled; the first run compiles them, about 90 s.
"""

# %%
# The scenario
# ------------
# ``build_case`` turns one case of the file into its plant, controller, reference and
# settings; the sensing and actuation stages are in the settings.

# sphinx_gallery_thumbnail_number = 2
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np

import ndob
from ndob.analysis.collision import Detector
from ndob.observers import MomentumObserver
from ndob.scenario import build_case, bundled_scenario, load_scenario

scenario = load_scenario(bundled_scenario("panda_realistic"))
case = build_case(scenario, "dob")
print("sensing:  ", [type(stage).__name__ for stage in case.settings.sensing])
print("actuation:", [type(stage).__name__ for stage in case.settings.actuation])
print("torque limits [N·m]:", case.settings.torque_limit)
print("disturbance:", [type(term).__name__ for term in case.plant.disturbance.terms])

# %%
# Three controllers
# -----------------
# The file's two cases (``no_dob``: computed torque alone, ``dob``: with the paper's
# observer at ω = 20 rad/s), and a third built from the second by swapping its observer
# for the generalized-momentum observer at the same bandwidth: a disturbance-compensated
# controller *wraps* a law and an observer, so the swap is one ``replace``.

model = case.controller.law.model
controllers = {
    "no observer": build_case(scenario, "no_dob").controller,
    "paper": case.controller,
    "momentum": replace(case.controller, observer=MomentumObserver.from_bandwidth(model, 20.0)),
}
runs = {
    name: ndob.simulate(case.plant, controller, case.reference, case.settings)
    for name, controller in controllers.items()
}
for name, result in runs.items():
    rms = np.sqrt(np.mean(result.position_error**2))
    print(f"{name:12s} path {result.metadata['path']}: tracking RMS {1e3 * rms:.2f} mrad")

# %%
# Tracking
# --------
# Without an observer, friction on the light wrist dominates the error. The paper's
# observer cuts it by an order of magnitude; the momentum observer at the same ω less, as
# its K_O = ωI gives the wrist no more bandwidth than the shoulder, whereas the paper's
# α M⁻¹ gives the light joints more. The collision at 1.5 s (grey band) shows in every run.

fig, ax = plt.subplots(figsize=(9, 4))
for name, result in runs.items():
    ax.semilogy(result.t, 1e3 * np.linalg.norm(result.position_error, axis=1), lw=1.0, label=name)
ax.axvspan(1.5, 1.52, color="grey", alpha=0.3, label="collision, 40 N at the tool")
ax.set_xlabel("time [s]")
ax.set_ylabel("‖q_d − q‖ over the 7 joints [mrad]")
ax.set_title("Panda, computed torque through libfranka's command path")
ax.grid(alpha=0.3, which="both")
ax.legend(fontsize=8)
fig.tight_layout()

# %%
# Detecting the collision
# -----------------------
# A static threshold per joint on ``|τ̂_j|`` (2 N·m on joints 1–4, 1 N·m on the wrist: above
# what friction and noise leave in τ̂), with a 0.1 s hold-off, as in the scenario's
# ``[compare]`` section. The same ``Detector`` runs online with ``ndob.online.Monitor``.

detector = Detector(threshold=(2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0), hold_off=0.1)
found = {}
for name in ("paper", "momentum"):
    result = runs[name]
    after = result.t >= 0.5  # the start-up transient is not a collision
    detections = detector.detect(result.t[after], result.tau_hat[after])
    found[name] = detections.times
    delays = ", ".join(f"{1e3 * (t - 1.5):.0f} ms" for t in detections.times)
    print(f"{name:9s} detections at {np.round(detections.times, 3)} s: delay {delays}")

# %%
# τ̂ around the collision: the true lumped disturbance (friction and the push through Jᵀ)
# and each observer's estimate on the four joints the push loads most, with the
# thresholds and the first detection.

window = (runs["paper"].t > 1.45) & (runs["paper"].t < 1.65)
before = runs["paper"].tau_d[np.searchsorted(runs["paper"].t, 1.49)]
loaded = np.argsort(-np.abs(runs["paper"].tau_d[window] - before).max(axis=0))[:4]
fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
for ax, j in zip(axes.flat, sorted(loaded), strict=True):
    t = runs["paper"].t[window]
    ax.plot(t, runs["paper"].tau_d[window, j], color="black", lw=1.2, label="true $\\tau_d$")
    for name, style in (("paper", "--"), ("momentum", "-.")):
        ax.plot(t, runs[name].tau_hat[window, j], ls=style, lw=1.2, label=f"$\\hat\\tau_d$, {name}")
    theta = detector.threshold[j]
    ax.axhline(theta, color="red", lw=0.8, ls=":", label="threshold ±θ")
    ax.axhline(-theta, color="red", lw=0.8, ls=":")
    for name, color in (("paper", "C0"), ("momentum", "C1")):
        if found[name].size:
            ax.axvline(found[name][0], color=color, lw=0.8, alpha=0.6)
    ax.set_title(f"{model.joint_names[j]}")
    ax.set_ylabel("torque [N·m]")
    ax.grid(alpha=0.3)
for ax in axes[-1]:
    ax.set_xlabel("time [s] (vertical lines: first detection)")
axes[0, 0].legend(fontsize=7)
fig.suptitle("Panda: a 40 N, 20 ms push at the tool at 1.5 s")
fig.tight_layout()
plt.show()
