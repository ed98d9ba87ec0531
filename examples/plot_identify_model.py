"""
Identifying a model from a log, then observing with it
======================================================

An observer estimates whatever its model lacks. On the real Panda log the bundled URDF
(CAD inertias, the Franka hand that the log was recorded without, no friction) leaves
0.3–3 N·m per joint in τ̂. This example identifies, from the log and the URDF's kinematics
alone, the bodies, armature, friction and torque-sensor offsets (weighted least squares on
Pinocchio's regressor, then every body's pseudo-inertia kept positive semidefinite),
checks the fit on a held-out part of the log, and replays the log through the momentum
observer with the prior and the identified model.

The log is GPL-3.0 and not shipped with ndob: it is read from ``ndob.logs.data_dir()``
(``$NDOB_DATA_DIR``, else ``../shared/data`` beside the repository); without it, this
example says so and stops after the first cell.

Runs in about 9 s once its loops are compiled; the first run compiles them, about 25 s.
"""

# %%
# The log
# -------
# ``time_base="ticks"`` rebuilds the robot's 1 kHz clock from the logger's stamps
# (``docs/data.md``).

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import ndob
from ndob.identify import (
    FilterSpec,
    IdentifyOptions,
    Split,
    load_identified,
    read_friction,
    run_identification,
)
from ndob.identify.report import write_identify
from ndob.logs import data_dir, load_panda_excitation
from ndob.models import load

folder = data_dir() / "panda_excitation"
panda = load("panda")
if folder.is_dir():
    log = load_panda_excitation(folder, time_base="ticks", model=panda)
    print(f"{log.n_samples} samples over {log.duration:.2f} s, {log.n_joints} joints")
else:
    log = None
    print(
        f"The Panda log is not on this machine: {folder} does not exist. It is GPL-3.0 and "
        "not shipped with ndob; get Trajectory_1 of marcocognetti/FrankaEmikaPandaDynModel "
        "(docs/data.md) and set NDOB_DATA_DIR to the folder holding panda_excitation/. "
        "Nothing more to show here."
    )

# %%
# Identify
# --------
# Fit on the first 14.61 s (70 %), keep the rest to judge the model. q, q̇ and τ go
# through the same zero-phase 10 Hz filter (q̈ from the filtered q̇), so that the filter's
# delay cannot look like a model error. Two friction forms: viscous + Coulomb (linear,
# fitted with the bodies) and Gaz et al.'s sigmoid.

if log is not None:
    run = run_identification(
        log,
        panda,
        Split(at=14.61, fit="before"),
        FilterSpec(10.0),
        IdentifyOptions(forms=("viscous_coulomb", "sigmoid")),
    )
    held_out = {
        "bundled URDF": run.prior_residual["held-out"],
        "identified, viscous + Coulomb": run.main.residual[("viscous_coulomb", "held-out")],
        "identified, sigmoid friction": run.main.residual[("sigmoid", "held-out")],
    }
    for label, values in held_out.items():
        print(f"{label:30s} held-out RMS [N·m]: {np.array2string(values, precision=3)}")

    fig, ax = plt.subplots(figsize=(9, 4))
    joints = np.arange(log.n_joints)
    width = 0.8 / len(held_out)
    for i, (label, values) in enumerate(held_out.items()):
        ax.bar(joints + (i - 1) * width, values, width, label=label)
    ax.set_xticks(joints, [f"q{j + 1}" for j in joints])
    ax.set_ylabel("RMS of τ − τ_model, held-out part [N·m]")
    ax.set_title("Real Panda: torque the model does not explain, on t ≥ 14.61 s (not fitted)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.tight_layout()

# %%
# Use it in an observer
# ---------------------
# ``ndob identify`` writes ``model.urdf`` and ``friction.toml``; ``load_identified`` reads
# them back as a model every path of ndob runs (simulation, replay, ``ndob.online``).
# Friction and the sensor offset are not rigid-body dynamics: a replay takes the
# identified friction out of the logged τ (``friction=``), so τ̂ is what is left.

if log is not None:
    with tempfile.TemporaryDirectory() as out:
        write_identify(run, out, prior_name="panda", figures=False)
        identified = load_identified(Path(out) / "model.urdf")
        sigmoid = read_friction(Path(out) / "friction.toml").tables["sigmoid"]
    masses = {
        name: [model.pin_model.inertias[i].mass for i in range(1, log.n_joints + 1)]
        for name, model in (("bundled URDF", panda), ("identified", identified))
    }
    for name, values in masses.items():  # the last body carries the hand in the URDF
        print(f"{name:13s} body masses [kg]: {np.array2string(np.array(values), precision=2)}")

    before = ndob.replay(log, panda, ["momentum"], bandwidth=20.0)
    after = ndob.replay(log, identified, ["momentum"], bandwidth=20.0, friction=sigmoid)
    rms_before = before.summary("momentum")["rms"]
    rms_after = after.summary("momentum")["rms"]
    print("momentum |τ̂| RMS over the whole log [N·m]:")
    print("  bundled URDF:           ", np.array2string(rms_before, precision=3))
    print("  identified + friction:  ", np.array2string(rms_after, precision=3))

    fig, axes = plt.subplots(4, 2, figsize=(10, 8.5), sharex=True)
    for j, ax in enumerate(axes.flat[: log.n_joints]):
        ax.plot(before.t, before.tau_hat["momentum"][:, j], lw=0.6, label="bundled URDF")
        ax.plot(after.t, after.tau_hat["momentum"][:, j], lw=0.6, label="identified model")
        ax.set_ylabel(f"q{j + 1}: τ̂ [N·m]")
        ax.grid(alpha=0.3)
    axes.flat[-1].set_visible(False)
    for ax in (axes[-1, 0], axes[-2, 1]):
        ax.set_xlabel("time [s]")
        ax.xaxis.set_tick_params(labelbottom=True)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Real Panda: momentum observer's τ̂ (ω = 20 rad/s), no contact in the log")
    fig.tight_layout()
plt.show()
