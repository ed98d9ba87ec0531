"""
Your own arm from a URDF
========================

ndob runs any serial manipulator a URDF describes: Pinocchio reads the file, ndob compiles
its mass matrix, Coriolis and gravity terms into the closed loop. This example takes a
robot ndob does not bundle, the UFactory xArm 7 of ``example-robot-data`` (installed with
ndob, nothing is downloaded), checks the model, checks the controller's gains against
Theorem 1, and tracks a reference with the paper's observer on a plant that is heavier
than the model and has friction.

Runs in about 7 s once its loops are compiled; the first run compiles them, about 60 s.
"""

# %%
# Load the model
# --------------
# With a file of your own, this is ``from_urdf("my_arm.urdf", tool_frame="tool0")``.
# ``check_model`` tests what every model must satisfy: M symmetric positive definite,
# Ṁ − 2C skew-symmetric, and C q̇ + G equal to Pinocchio's bias forces.

import matplotlib.pyplot as plt
import numpy as np

import ndob
from ndob.controllers import ComputedTorque, DisturbanceCompensated, check_theorem1
from ndob.disturbances import StribeckFriction
from ndob.errors import UnstableSampledLoop
from ndob.models import check_model, from_urdf, scaled, with_payload
from ndob.models.robots import example_robot_data_file
from ndob.observers import NoObserver, PaperObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SimulationSettings

urdf = example_robot_data_file("xarm_description/urdf/xarm7.urdf")
arm = from_urdf(urdf, tool_frame="link_eef", name="xarm7")
print(arm.n_joints, "joints:", ", ".join(arm.joint_names))
print(check_model(arm))

inertias = np.linalg.eigvalsh(arm.mass_matrix(np.zeros(arm.n_joints)))
print(f"eigenvalues of M(0): {inertias.min():.2e} to {inertias.max():.2f} kg·m²")

# %%
# The plant: heavier than the model, a payload, friction
# ------------------------------------------------------
# The controller keeps the URDF's model; the plant is a *new* model with 10 % heavier links
# and a 0.5 kg payload at the tool, plus Stribeck friction (eq. 18) on every joint. All of
# it is disturbance the observer has to estimate.

plant_model = scaled(with_payload(arm, 0.5), mass_factors=1.1)
friction = StribeckFriction(
    coulomb=(1.0, 1.0, 0.8, 0.8, 0.3, 0.3, 0.2),
    static=(1.5, 1.5, 1.2, 1.2, 0.5, 0.5, 0.3),
    viscous=(0.5, 0.5, 0.4, 0.4, 0.1, 0.1, 0.05),
    stribeck_velocity=(0.1,) * 7,
    smooth_epsilon=0.01,
)
plant = RigidBodyPlant(plant_model, friction, step=2.5e-4)

# %%
# Gains and Theorem 1
# -------------------
# Computed torque with K_p = 100, K_v = 20 (eq. 9); the paper's observer tuned to an
# estimation bandwidth of 20 rad/s: α = ω λ_max(M(0)). Theorem 1 asks K_v > γI and
# K_p + γK_v − γ²I > 0; with γ = 10 both hold.

kp, kv, gamma = 100.0, 20.0, 10.0
observer = PaperObserver.from_bandwidth(arm, 20.0, gamma=gamma)
print(f"alpha = {observer.alpha:.2f}, discretization = {observer.discretization!r}")
report = check_theorem1(kp, kv, observer.alpha, gamma, n_joints=arm.n_joints)
print("Theorem 1 holds:", report.all_hold)

# %%
# Real arms have light wrists (here λ_min(M) ≈ 1e-4 kg·m²). The forward-Euler form of the
# observer is stable only while α λ_max(M⁻¹) T < 2, so ``from_bandwidth`` picks the form
# implicit in the estimate. Asking for forward Euler is refused before the run, with the
# joint and the α that would work:

law = ComputedTorque.create(arm, kp=kp, kv=kv)
reference = Sinusoid.create(
    amplitude=(0.4, 0.3, 0.4, 0.3, 0.5, 0.5, 0.5),
    frequency=(0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5),
)
settings = SimulationSettings(duration=8.0)

euler = PaperObserver(arm, alpha=observer.alpha, gamma=gamma, discretization="euler")
try:
    ndob.simulate(plant, DisturbanceCompensated(law, euler), reference, settings)
except UnstableSampledLoop as exc:
    print("refused:", str(exc)[:400], "...")

# %%
# Track the reference
# -------------------
# The same loop with no observer (computed torque alone) and with the paper's observer.

runs = {
    "computed torque": ndob.simulate(
        plant, DisturbanceCompensated(law, NoObserver(arm.n_joints)), reference, settings
    ),
    "with the paper's observer": ndob.simulate(
        plant, DisturbanceCompensated(law, observer), reference, settings
    ),
}
for label, result in runs.items():
    rms = np.sqrt(np.mean(result.position_error**2, axis=0))
    print(f"{label:26s} path {result.metadata['path']}, RMS error per joint [mrad]:")
    print("   ", np.array2string(1e3 * rms, precision=2))

# %%
# The tracking error of each joint, and what the observer estimated against the true
# disturbance (friction and the model's error, recorded by the plant):

fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
for ax, (label, result) in zip(axes, runs.items(), strict=True):
    for j, joint in enumerate(result.joint_names):
        ax.plot(result.t, 1e3 * result.position_error[:, j], lw=1.0, label=joint)
    ax.set_ylabel("Δq = q_d − q [mrad]")
    ax.set_title(f"xArm 7: {label}")
    ax.grid(alpha=0.3)
axes[0].legend(ncol=7, fontsize=8, loc="upper right")
axes[1].set_xlabel("time [s]")
fig.tight_layout()

dob = runs["with the paper's observer"]
fig, axes = plt.subplots(2, 2, figsize=(10, 5.5), sharex=True)
for ax, j in zip(axes.flat, (0, 1, 3, 5), strict=True):
    ax.plot(dob.t, dob.tau_d[:, j], color="black", lw=1.0, label="true $\\tau_d$")
    ax.plot(dob.t, dob.tau_hat[:, j], ls="--", lw=1.2, label="estimate $\\hat\\tau_d$")
    ax.set_title(dob.joint_names[j])
    ax.set_ylabel("torque [N·m]")
    ax.grid(alpha=0.3)
for ax in axes[-1]:
    ax.set_xlabel("time [s]")
axes[0, 0].legend(fontsize=8)
fig.suptitle("xArm 7: lumped disturbance and the paper's observer's estimate")
fig.tight_layout()
plt.show()
