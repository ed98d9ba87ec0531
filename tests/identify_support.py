"""Known answers for the identification tests: a perturbed Panda, a Fourier excitation, and
the torques Pinocchio's rnea gives for them (with known armature, friction and offsets)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import pinocchio as pin

import fuzz_support as fz
from ndob.identify.parameters import layout_of, prior_vector
from ndob.identify.signals import Signals
from ndob.models import PinocchioModel, load

RATE = 1000.0


def perturbed_inertia(inertia: pin.Inertia, rng: np.random.Generator, spread: float) -> pin.Inertia:
    """Mass, centre of mass and principal moments each scaled by U(1 ± spread), the
    principal axes kept; resampled until the moments satisfy the triangle inequality, so the
    body stays physically consistent (its pseudo-inertia positive definite). A degenerate
    prior that never does (a rod, a DH table's zero moments) is scaled as a whole."""
    values, axes = np.linalg.eigh(inertia.inertia)
    values = np.clip(values, 0.0, None)  # round-off below zero in a degenerate body
    scaled = values * rng.uniform(1 - spread, 1 + spread)  # one factor keeps the prior's shape
    for _ in range(1000):
        trial = values * rng.uniform(1 - spread, 1 + spread, 3)
        a, b, c = np.sort(trial)
        if a + b > c:
            scaled = trial
            break
    mass = inertia.mass * rng.uniform(1 - spread, 1 + spread)
    com = inertia.lever * rng.uniform(1 - spread, 1 + spread, 3)
    rotational = axes @ np.diag(scaled) @ axes.T
    return pin.Inertia(mass, com, 0.5 * (rotational + rotational.T))


@dataclass(frozen=True)
class Truth:
    """The plant the synthetic log comes from."""

    model: PinocchioModel  # true bodies and armature
    viscous: np.ndarray
    coulomb: np.ndarray
    offset: np.ndarray
    epsilon: float

    @property
    def theta(self) -> np.ndarray:
        layout = layout_of(self.model.pin_model)
        theta = prior_vector(self.model.pin_model)
        theta[layout.group("viscous")] = self.viscous
        theta[layout.group("coulomb")] = self.coulomb
        theta[layout.group("offset")] = self.offset
        return theta

    def friction(self, dq: np.ndarray) -> np.ndarray:
        return self.viscous * dq + self.coulomb * np.tanh(dq / self.epsilon) + self.offset

    def torque(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        pm = self.model.pin_model
        data = pm.createData()
        rigid = np.stack([pin.rnea(pm, data, q[k], dq[k], ddq[k]) for k in range(q.shape[0])])
        return rigid + self.friction(dq)


def truth(seed: int = 0, spread: float = 0.2, epsilon: float = 0.01) -> Truth:
    """A Panda with every body perturbed by ±`spread`, armature and friction drawn at random."""
    rng = np.random.default_rng(seed)
    prior = load("panda")
    pm = prior.pin_model.copy()
    for j in range(1, pm.njoints):
        pm.inertias[j] = perturbed_inertia(pm.inertias[j], rng, spread)
    n = pm.nv
    pm.armature = rng.uniform(0.01, 0.1, n)
    model = PinocchioModel(pm, tool_frame=prior.tool_frame, name="panda_true")
    return Truth(
        model,
        viscous=rng.uniform(0.05, 0.5, n),
        coulomb=rng.uniform(0.1, 0.8, n),
        offset=rng.uniform(-0.5, 0.5, n),
        epsilon=epsilon,
    )


def excitation(
    model: PinocchioModel,
    duration: float,
    rate: float,
    seed: int = 1,
    still: tuple[int, ...] = (),
    harmonics: int = 5,
    base_frequency: float = 0.2,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, q, q̇, q̈) of a finite Fourier series per joint (the excitation form of Swevers et
    al. 1997) about the middle of the joint range, within 35 % of it; `still` joints stay at
    their middle."""
    rng = np.random.default_rng(seed)
    pm = model.pin_model
    n = pm.nv
    low, high = pm.lowerPositionLimit[:n], pm.upperPositionLimit[:n]
    middle, half = (low + high) / 2, (high - low) / 2
    t = np.arange(int(round(duration * rate))) / rate
    w = 2 * np.pi * base_frequency * np.arange(1, harmonics + 1)
    a = rng.normal(size=(n, harmonics)) / np.arange(1, harmonics + 1)
    b = rng.normal(size=(n, harmonics)) / np.arange(1, harmonics + 1)
    phase = w[None, :] * t[:, None]
    shape = np.einsum("th,jh->tj", np.sin(phase), a) + np.einsum("th,jh->tj", np.cos(phase), b)
    d1 = np.einsum("th,jh->tj", np.cos(phase) * w, a) - np.einsum("th,jh->tj", np.sin(phase) * w, b)
    d2 = -np.einsum("th,jh->tj", np.sin(phase) * w**2, a) - np.einsum(
        "th,jh->tj", np.cos(phase) * w**2, b
    )
    gain = 0.35 * half / np.abs(shape).max(axis=0)
    gain[list(still)] = 0.0
    return t, middle + gain * shape, gain * d1, gain * d2


def signals(
    truth_: Truth,
    duration: float = 10.0,
    rate: float = 200.0,
    seed: int = 1,
    noise: float = 0.0,
    still: tuple[int, ...] = (),
) -> Signals:
    """Exact states of `excitation` and the true torque, plus white noise of `noise` × the
    RMS torque of each joint (a seeded generator)."""
    t, q, dq, ddq = excitation(truth_.model, duration, rate, seed, still)
    tau = truth_.torque(q, dq, ddq)
    if noise:
        rng = np.random.default_rng(seed + 1000)
        tau = tau + rng.normal(size=tau.shape) * noise * np.sqrt(np.mean(tau**2, axis=0))
    return Signals(t, q, dq, ddq, tau, truth_.model.joint_names)


def gappy_ticks(count: int, seed: int, share: float = 0.08) -> np.ndarray:
    """Tick indices 0..count−1 with about `share` of them skipped (gaps of 1–5 ticks)."""
    rng = np.random.default_rng(seed)
    keep = np.ones(count, bool)
    for start in rng.choice(np.arange(5, count - 10), int(share * count / 3), replace=False):
        keep[start : start + rng.integers(1, 6)] = False
    keep[[0, -1]] = True
    return np.flatnonzero(keep)


def write_log(root, seconds: float = 6.0, seed: int = 7, noise: float = 0.01):
    """A synthetic Panda log on a 1 kHz ticks clock with gaps, as CSV + mapping."""
    plant = truth(seed=seed)
    ticks = gappy_ticks(int(seconds * RATE), seed)
    _, q_all, dq_all, ddq_all = excitation(
        plant.model, seconds, RATE, seed=seed + 1, base_frequency=0.5
    )  # 2 s period: the fit part holds two of them
    q, dq, ddq = q_all[ticks], dq_all[ticks], ddq_all[ticks]
    tau = plant.torque(q, dq, ddq)
    rng = np.random.default_rng(seed)
    tau = tau + rng.normal(size=tau.shape) * noise * np.sqrt(np.mean(tau**2, axis=0))
    stamps = ticks / RATE + rng.uniform(-2e-4, 2e-4, ticks.size)  # a logger's jitter
    stamps[0] = 0.0
    frame = {"t": stamps}
    for name, values in (("q", q), ("dq", dq), ("tau", tau)):
        for j in range(7):
            frame[f"{name}{j + 1}"] = values[:, j]
    pd.DataFrame(frame).to_csv(root / "log.csv", index=False)
    joints = [f"panda_joint{j}" for j in range(1, 8)]
    mapping = {
        "log": {"file": "log.csv", "format": "csv", "joint_names": joints, "model": "panda"},
        "time": {"column": "t", "unit": "s", "base": "ticks", "rate": RATE},
        "q": {"columns": [f"q{j}" for j in range(1, 8)], "unit": "rad"},
        "dq": {"columns": [f"dq{j}" for j in range(1, 8)], "unit": "rad/s"},
        "tau": {"columns": [f"tau{j}" for j in range(1, 8)], "unit": "N*m"},
    }
    (root / "map.toml").write_text(fz.dumps(mapping))
    return plant
