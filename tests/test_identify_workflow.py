"""Issue 18's whole workflow on a simulated Panda, through the command line as a user runs it:
`design_excitation` → a closed-loop log of a plant whose links are ±20 % off the URDF, with
Stribeck friction and sensor noise → `ndob identify` → `ndob replay` with the identified
model and its friction table.

Known answer: the plant's friction and link parameters are what τ̂ shows with the URDF's
model; with the identified model and friction taken out, τ̂ must fall to the level the
sensor noise alone leaves. That level is measured here on a log of the same motion whose τ
is the plant's own inverse dynamics plus the same noise (no model error at all), replayed
with the plant's true model.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

import excite_support as S
from ndob.cli import main
from ndob.logs import RobotLog


def _npz(path, log) -> None:  # type: ignore[no-untyped-def]
    np.savez(
        path,
        time=log.time,
        q=log.q,
        dq=log.dq,
        tau=log.tau,
        joint_names=np.array(log.joint_names),
    )


def _rms(folder) -> np.ndarray:  # type: ignore[no-untyped-def]
    frame = pd.read_parquet(folder / "tau_hat.parquet")
    cols = [c for c in frame.columns if c.startswith("tau_hat.momentum[")]
    late = frame["t"] > 0.5  # past the observer's start
    return np.sqrt((frame.loc[late, cols].to_numpy() ** 2).mean(axis=0))


def test_excite_record_identify_replay_brings_tau_hat_to_the_noise_level(tmp_path):
    log = S.simulated_log(False, "stribeck", True)
    _npz(tmp_path / "run.npz", log)
    (tmp_path / "identify.toml").write_text(
        '[log]\nfile = "run.npz"\nperiod = 0.001\n[model]\nname = "panda"\n'
        '[split]\nfraction = 0.7\nfit = "before"\nreverse = false\n'
        "[filter]\ncutoff = 20.0\n"
        '[friction]\nforms = ["viscous_coulomb", "stribeck"]\n'
    )
    assert main(["identify", str(tmp_path / "identify.toml"), "--out", str(tmp_path / "id")]) == 0
    observers = "[observers]\nmomentum = { bandwidth = 20.0 }\n"
    head = '[log]\nfile = "run.npz"\nperiod = 0.001\n'
    (tmp_path / "urdf.toml").write_text(head + '[model]\nname = "panda"\n' + observers)
    (tmp_path / "identified.toml").write_text(
        head
        + '[model]\nidentified = "id/model.urdf"\n'
        + '[replay]\nfriction = "id/friction.toml"\nfriction_form = "stribeck"\n'
        + observers
    )
    for name in ("urdf", "identified"):
        out = tmp_path / f"replay_{name}"
        assert main(["replay", str(tmp_path / f"{name}.toml"), "--out", str(out)]) == 0
    # The floor: the same motion, τ = the plant's inverse dynamics, the same sensor noise.
    plant = S.plants()[0]
    exact = S.pinocchio_log(
        plant, S.reference_trajectory(S.excitation().reference), S.DURATION, tau_noise=S.NOISE[2]
    )
    rng = np.random.default_rng(1)
    noisy = RobotLog(
        exact.time,
        exact.q + rng.normal(0.0, S.NOISE[0], exact.q.shape),
        exact.tau,
        exact.joint_names,
        dq=exact.dq + rng.normal(0.0, S.NOISE[1], exact.dq.shape),
    )
    _npz(tmp_path / "exact.npz", noisy)
    # replayed with the *plant's* model, written as a URDF as the identified model is
    from ndob.identify.urdf import urdf_text

    (tmp_path / "plant.urdf").write_text(urdf_text(plant))
    (tmp_path / "floor.toml").write_text(
        '[log]\nfile = "exact.npz"\nperiod = 0.001\n[model]\nname = "plant.urdf"\n' + observers
    )
    assert main(["replay", str(tmp_path / "floor.toml"), "--out", str(tmp_path / "floor")]) == 0
    before, after = _rms(tmp_path / "replay_urdf"), _rms(tmp_path / "replay_identified")
    floor = _rms(tmp_path / "floor")
    assert np.all(after < 0.25 * before), (before, after)
    # Within 3× the noise-only level on every joint, or 0.05 N·m (the Stribeck steps at the
    # velocity reversals are what a smooth fit of them leaves).
    assert np.all(after < np.maximum(3.0 * floor, 0.05)), (after, floor)
