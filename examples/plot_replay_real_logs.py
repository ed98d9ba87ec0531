"""
Replaying real Panda and UR10 logs
==================================

An observer run over a measured log shows what the robot's model does not explain. This
example replays two logs recorded on real arms through ndob's observers (the same compiled
kernels ``ndob.simulate`` runs, each sample with its own Δt):

- a Franka Emika Panda in free motion at 1 kHz with link-side torque sensors (Gaz et al.,
  IEEE RA-L 2019; GPL-3.0, so ndob does not ship it: it is read from
  ``ndob.logs.data_dir()``, ``$NDOB_DATA_DIR`` or ``../shared/data`` beside the repository);
- a Universal Robots UR10 at 100 Hz with motor currents and contacts on link 4
  (S. Mikhel's ext_observer, MIT; copies ship with ndob), where thresholds calibrated on a
  log at rest detect the contacts.

Runs in about 5 s once its loops are compiled; the first run compiles them, about 40 s.
"""

# %%
# The Panda log
# -------------
# Its stamps are the logging computer's clock: about 1 250 readings repeat and 1 560
# intervals skip robot ticks. ``time_base="ticks"`` rebuilds the robot's 1 kHz clock
# (repeats merged, skipped ticks kept as gaps; ``docs/data.md``). Where the data folder is
# absent, this part says so and the UR10 part still runs.

import matplotlib.pyplot as plt
import numpy as np

import ndob
from ndob.analysis.calibration import calibrate
from ndob.logs import bundled_ur10, data_dir, load_panda_excitation, load_ur10_ext_observer
from ndob.models import load

panda_folder = data_dir() / "panda_excitation"
if panda_folder.is_dir():
    panda = load("panda")
    panda_log = load_panda_excitation(panda_folder, time_base="ticks", model=panda)
    meta = panda_log.metadata
    print(
        f"Panda log: {panda_log.n_samples} samples over {panda_log.time[-1] - panda_log.time[0]:.2f}"
        f" s; {meta['repeats_merged']} repeats merged, {meta['ticks_skipped']} ticks skipped"
    )
else:
    panda_log = None
    print(
        f"The Panda log is not on this machine: {panda_folder} does not exist. It is GPL-3.0 "
        "and not shipped with ndob; get Trajectory_1 of marcocognetti/FrankaEmikaPandaDynModel "
        "(docs/data.md) and set NDOB_DATA_DIR to the folder holding panda_excitation/. "
        "Skipping the Panda part."
    )

# %%
# Replay: three observers at ω = 20 rad/s on the bundled Panda URDF (CAD inertias, the
# Franka hand included although the log was recorded without it, no friction). With no
# contact in the log, τ̂ is the model's error: friction, the hand, the inertias.

if panda_log is not None:
    panda_replay = ndob.replay(panda_log, panda, ["momentum", "paper", "eso"], bandwidth=20.0)
    for name in panda_replay.observers:
        rms = panda_replay.summary(name)["rms"]
        print(f"{name:9s} |τ̂| RMS per joint [N·m]: {np.array2string(rms, precision=2)}")

    fig, axes = plt.subplots(4, 2, figsize=(10, 8.5), sharex=True)
    for j, ax in enumerate(axes.flat[: panda_replay.n_joints]):
        for name, style in (("momentum", "-"), ("eso", "--")):
            ax.plot(panda_replay.t, panda_replay.tau_hat[name][:, j], ls=style, lw=0.7, label=name)
        ax.set_ylabel(f"q{j + 1}: τ̂ [N·m]")
        ax.grid(alpha=0.3)
    axes.flat[-1].set_visible(False)
    for ax in (axes[-1, 0], axes[-2, 1]):
        ax.set_xlabel("time [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Real Panda, free motion: τ̂ of two observers = what the URDF lacks")
    fig.tight_layout()

# %%
# The UR10 logs
# -------------
# 100 Hz, absolute stamps about 10 ms apart and uneven: ``time_base="stamps"``. The joint
# torque is motor current × the drive gains. ``link4`` is motion with contacts on link 4
# (not labelled), ``ur-static`` the arm at rest.

ur10 = load("ur10")
link4 = load_ur10_ext_observer(bundled_ur10("link4"), time_base="stamps", model=ur10)
rest = load_ur10_ext_observer(bundled_ur10("ur-static"), time_base="stamps", model=ur10)
print(f"link4: {link4.n_samples} samples, {link4.time[-1] - link4.time[0]:.1f} s")
print(f"ur-static: {rest.n_samples} samples, {rest.time[-1] - rest.time[0]:.1f} s")

# %%
# Thresholds from the log at rest: the 0.999-quantile of ``|τ̂_j|`` × 1.1 on joints 1–3 (a
# force on link 4 loads them; the wrist's τ̂ is its own friction), then detection on the
# moving log with a 0.5 s hold-off.

quiet = ndob.replay(rest, ur10, ["momentum"], bandwidth=20.0).tau_hat["momentum"]
cal = calibrate(
    rest.time, quiet[:, :3], method="quantile", quantile=0.999, margin=1.1, hold_off=0.5
)
print(
    "thresholds [N·m]:", np.round(cal.thresholds, 1),
    "false alarms a minute at rest:", cal.false_alarms_per_minute,
)  # fmt: skip

moving = ndob.replay(link4, ur10, ["momentum", "paper"], bandwidth=20.0)
found = cal.detector.detect(moving.t, moving.tau_hat["momentum"][:, :3])
t0 = moving.t[0]
print("detections, s from the log's start:", np.round(found.times - t0, 2))

fig, axes = plt.subplots(4, 1, figsize=(10, 8.5), sharex=True)
for j in range(3):
    ax = axes[j]
    ax.plot(moving.t - t0, moving.tau_hat["momentum"][:, j], lw=0.9, label="τ̂, momentum")
    ax.plot(moving.t - t0, moving.tau_hat["paper"][:, j], lw=0.9, ls="--", label="τ̂, paper")
    for sign in (1, -1):
        ax.axhline(sign * cal.thresholds[j], color="red", lw=0.8, ls=":")
    for t in found.times:
        ax.axvline(t - t0, color="black", lw=0.8, alpha=0.5)
    ax.set_ylabel(f"q{j + 1}: τ̂ [N·m]")
    ax.grid(alpha=0.3)
axes[0].legend(fontsize=8, loc="upper right")
axes[3].plot(moving.t - t0, moving.dq[:, :3], lw=0.9)
axes[3].legend(["q̇1", "q̇2", "q̇3"], fontsize=8, loc="upper right")
axes[3].set_ylabel("measured q̇ [rad/s]")
axes[3].set_xlabel(
    "time from the log's start [s] (vertical lines: detections; dotted: ±thresholds)"
)
axes[3].grid(alpha=0.3)
fig.suptitle("Real UR10, link4 log: τ̂ of joints 1-3 with thresholds from the log at rest")
fig.tight_layout()

# %%
# The first two detections, at about 3.7 s and 9.7 s, are contacts visible in the currents
# (τ̂ of joints 1–3 rises together while q̇1 dips); the third, at 16.8 s, is an abrupt stop
# that the URDF, with no rotor inertia or friction, cannot explain. Without friction in
# the model, τ̂ steps by about ±20 N·m at each reversal of q̇: thresholds from rest hold
# for motion this slow only (``docs/data.md``).
plt.show()
