"""
The online estimator inside your own control loop
=================================================

``ndob.online.Estimator`` runs one observer, compiled, one control instant at a time, from
a loop you write: no simulator of ndob's around it. Here the loop is a plain Python
``for`` over 1 kHz ticks: a joint-space PD law with gravity compensation holds a Panda that carries a 2 kg payload its model
does not know, and is pushed at 1.5 s. The momentum observer estimates the disturbance;
the law subtracts the estimate; a ``Monitor`` on the fast part of the estimate flags the
push. The robot is simulated here
by a few lines of RK4 on ndob's rigid-body plant; on a real arm, those lines are the
robot's sensors and drives.

Runs in about 7 s once its loops are compiled; the first run compiles them, about 30 s.
"""

# %%
# The robot and its model
# -----------------------
# The controller's model is the bundled Panda URDF. The "real" robot is another model,
# the same arm with 2 kg at the tool, plus a 50 N, 30 ms push at the tool at 1.5 s.

import time

import matplotlib.pyplot as plt
import numpy as np

import ndob
from ndob.analysis.collision import Detector
from ndob.disturbances import Collision
from ndob.logs import RobotLog
from ndob.models import load, with_payload
from ndob.observers import MomentumObserver
from ndob.online import Estimator, Monitor
from ndob.simulation import RigidBodyPlant

model = load("panda")
robot = RigidBodyPlant(
    with_payload(model, 2.0),
    Collision(times=(1.5,), durations=(0.03,), wrenches=((50.0, 0.0, 0.0),)),
)

PERIOD = 1e-3  # s: the control loop's tick
DURATION = 3.0  # s
q_hold = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])  # rad
# libfranka's joint-impedance gains on joints 1-4; lower on the wrist, whose URDF has no
# rotor inertia (joint 7: 0.007 kg·m²), so that the sampled PD loop stays stable at 1 kHz.
kp = np.array([600.0, 600.0, 600.0, 600.0, 100.0, 100.0, 20.0])  # N·m/rad
kd = np.array([50.0, 50.0, 50.0, 50.0, 10.0, 10.0, 3.0])  # N·m·s/rad


def reference(t):
    """Hold the posture, swinging joints 1 and 4 slowly (rad, rad/s)."""
    swing = np.zeros(7)
    swing[[0, 3]] = 0.2
    return q_hold + swing * np.sin(np.pi * t), swing * np.pi * np.cos(np.pi * t)


def robot_step(t, q, dq, tau, dt):
    """The real robot over one tick under the held torque: one RK4 step of eq. (1)."""

    def f(t, x):
        return np.concatenate((x[7:], robot.acceleration(t, x[:7], x[7:], tau)))

    x = np.concatenate((q, dq))
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:7], x[7:]


# %%
# The estimator and the monitor
# -----------------------------
# ``Estimator`` compiles its step once, here, never inside the loop. ``update(q, dq, tau)``
# returns τ̂ at this instant, computed from the observer's state and this sample, then
# advances the state with τ, the torque applied until the next tick. The monitor makes
# the decisions ``Detector.detect`` makes on a recorded series, one tick at a time. A
# payload the model lacks holds τ̂ at several N·m for good, so the monitor watches
# τ̂ minus its own slow average (time constant 0.2 s): a push, not a load.

estimator = Estimator(model, MomentumObserver.from_bandwidth(model, 20.0), period=PERIOD)
monitor = Monitor(Detector(threshold=(2.0,) * 4 + (1.0,) * 3, hold_off=0.2), n_joints=7)
BASELINE_TIME = 0.2  # s

# %%
# The control loop
# ----------------
# Each tick: read q and q̇, compute the law, subtract the estimate, send τ. τ̂ depends on
# the state and on this instant's q and q̇ only, but ``update`` takes the τ it advances
# with, so the law uses the estimate of the previous tick (one tick, 1 ms, late).


def control_loop(compensate):
    steps = int(round(DURATION / PERIOD))
    log = {name: np.zeros((steps, 7)) for name in ("q", "dq", "q_d", "tau", "tau_hat", "fast")}
    t_axis, alarms, update_seconds = np.arange(steps) * PERIOD, [], 0.0
    q, dq = reference(0.0)
    estimator.reset(q, dq)
    monitor.reset()
    tau_hat, baseline = np.zeros(7), np.zeros(7)
    for k in range(steps):
        t = k * PERIOD
        q_d, dq_d = reference(t)
        tau = model.gravity(q) + kp * (q_d - q) + kd * (dq_d - dq)
        if compensate:
            tau = tau - tau_hat
        start = time.perf_counter()
        tau_hat = estimator.update(q, dq, tau).copy()  # the returned array is reused
        update_seconds += time.perf_counter() - start
        baseline += PERIOD / BASELINE_TIME * (tau_hat - baseline)
        fast = tau_hat - baseline
        if t >= 0.5 and monitor.update(t, fast):  # after the start-up transient
            alarms.append(t)
        for name, value in (("q", q), ("dq", dq), ("q_d", q_d), ("tau", tau), ("tau_hat", tau_hat)):
            log[name][k] = value
        log["fast"][k] = fast
        q, dq = robot_step(t, q, dq, tau, PERIOD)
    print(
        f"compensate={compensate}: detections at {np.round(alarms, 3)} s; "
        f"Estimator.update {1e6 * update_seconds / steps:.1f} µs per tick"
    )
    return t_axis, log


runs = {compensate: control_loop(compensate) for compensate in (False, True)}

# %%
# What it gives
# -------------
# Without compensation the PD law sags under the payload (gravity compensation uses the
# model's masses); subtracting τ̂ removes the sag within the observer's time constant,
# 1/ω = 50 ms. Both runs detect the push at 1.5 s.


fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
for compensate, style in ((False, "--"), (True, "-")):
    t, log = runs[compensate]
    label = "PD + G − τ̂" if compensate else "PD + G"
    error = 1e3 * np.linalg.norm(log["q_d"] - log["q"], axis=1)
    axes[0].plot(t, error, ls=style, label=label)
t, log = runs[True]
for j in (1, 3, 5):
    axes[1].plot(t, log["tau_hat"][:, j], label=f"τ̂, q{j + 1}")
    axes[2].plot(t, log["fast"][:, j], label=f"q{j + 1}")
axes[0].set_ylabel("‖q_d − q‖ [mrad]")
axes[0].set_title("Panda with an unknown 2 kg payload, pushed at 1.5 s")
axes[1].set_ylabel("estimate τ̂ [N·m]")
axes[1].set_title("Momentum observer (ω = 20 rad/s) in the loop, with compensation")
axes[2].axhline(2.0, color="red", lw=0.8, ls=":", label="threshold, q1-q4")
axes[2].axhline(-2.0, color="red", lw=0.8, ls=":")
axes[2].set_ylabel("τ̂ − slow average [N·m]")
axes[2].set_title("What the monitor watches (from 0.5 s)")
axes[2].set_xlabel("time [s]")
for ax in axes:
    ax.axvspan(1.5, 1.53, color="grey", alpha=0.3)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
fig.tight_layout()

# %%
# The loop's samples, recorded, are a log: ``ndob.replay`` runs the same observer kernels
# over it, and gives the τ̂ the loop saw.

t, log = runs[True]
recorded = RobotLog(
    time=t, q=log["q"], dq=log["dq"], tau=log["tau"], joint_names=model.joint_names,
    period=PERIOD, source="the control loop above",
)  # fmt: skip
replayed = ndob.replay(recorded, model, ["momentum"], bandwidth=20.0).tau_hat["momentum"]
print(f"largest |τ̂ online − τ̂ replayed|: {np.abs(replayed - log['tau_hat']).max():.1e} N·m")
plt.show()
