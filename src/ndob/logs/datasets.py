"""The two real logs of `../shared/data` (provenance, columns and traps: its README.md).

- `load_panda_excitation(folder)`: Franka Emika Panda, free motion, 21 s at about 1 kHz,
  measured link-side joint torques (Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, RA-L
  4(4), 2019; repository marcocognetti/FrankaEmikaPandaDynModel). **GPL-3.0**: ndob never
  copies it; it is read from `data_dir()`.
- `load_ur10_ext_observer(csv)`: Universal Robots UR10 at about 100 Hz with motor currents
  (S. Mikhel's ext_observer, branch `ur`; MIT). Copies ship in `ndob/data/ur10/` with their
  notice: `bundled_ur10("link4")`.

`data_dir()` is `$NDOB_DATA_DIR`, else `../shared/data` beside the repository's root.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ndob._validate import check_regular
from ndob.errors import ConfigError
from ndob.logs.assemble import Columns, assemble
from ndob.logs.log import RobotLog
from ndob.logs.mapping import LogSpec, SignalSpec
from ndob.logs.tables import load_log
from ndob.logs.timebase import require_policy

PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
PANDA_FILES = {
    "time": "exciting_traj_time.txt",
    "q": "exciting_traj_positions.txt",
    "dq": "exciting_traj_velocity.txt",
    "tau": "exciting_traj_torques.txt",
}
#: The robot's streaming rate (README: "the robot streams at 1 kHz").
PANDA_RATE = 1000.0

UR10_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: Drive gains K_i (N·m/A), τ_i = K_i I_i: identified by ext_observer's authors and given in
#: `../shared/data/README.md` (ext_observer, branch `ur`).
UR10_GAINS = (10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232)
UR10_RATE = 100.0
UR10_FILES = ("link4", "ur-static", "no_torque")


def data_dir() -> Path:
    """Where the shared real data are: `$NDOB_DATA_DIR`, else `<repo>/../shared/data`."""
    env = os.environ.get("NDOB_DATA_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3].parent / "shared" / "data"


def _folder(folder: str | Path | None, name: str) -> Path:
    path = Path(folder) if folder is not None else data_dir() / name
    if not path.is_dir():
        raise ConfigError(
            f"data folder {str(path)!r} does not exist; set NDOB_DATA_DIR to the folder that "
            f"holds {name}/ (see docs/data.md)"
        )
    return path


def _one_per_line(file: Path, joints: int) -> np.ndarray:
    check_regular(file, "log file")
    try:
        values = np.loadtxt(file, dtype=float, ndmin=1)
    except ValueError as exc:
        raise ConfigError(f"{file}: not one number per line ({str(exc)[:160]})") from None
    if values.ndim != 1:
        raise ConfigError(f"{file}: expected one value per line, got {values.shape[1]} per line")
    if joints > 1:
        if values.size % joints:
            raise ConfigError(
                f"{file}: {values.size} values is not a whole number of {joints}-joint samples"
            )
        # Joint after joint within each sample: row-major (N, 7). The other reading,
        # column-major, breaks q(t) = q(0) + ∫ q̇ dt by radians (tests/test_logs.py).
        return values.reshape(-1, joints)
    return values[:, None]


def load_panda_excitation(
    folder: str | Path | None = None,
    *,
    time_base: str | None = None,
    repeat_signals: tuple[str, ...] = ("q", "dq"),
    model: Any = None,
) -> RobotLog:
    """The Panda excitation log (README of `../shared/data`), in SI units.

    `time_base` (required): "ticks" (the robot's 1 kHz clock rebuilt, repeats merged,
    skipped ticks kept as gaps) or "stamps" (the logging computer's clock). `repeat_signals`: a row
    equal to the previous one in these is a repeated reading. The default compares q and q̇:
    in 107 rows both repeat to the last printed digit while the arm moves at up to 1.8 rad/s,
    yet τ_J changes as much as between any two samples (median 0.18 N·m on the joint that
    changes most): the state was not refreshed, the torque was. Such a row is merged into
    the one before, so that q and q̇ define the ticks, and its τ_J is dropped; give
    ("q", "dq", "tau") to keep those rows as samples of their own.
    """
    time_base = require_policy(time_base, "load_panda_excitation")
    path = _folder(folder, "panda_excitation")
    columns = {}
    for signal, name in PANDA_FILES.items():
        values = _one_per_line(path / name, 1 if signal == "time" else 7)
        labels = (
            (repr(name),) if signal == "time" else tuple(f"{name!r} joint {j}" for j in range(1, 8))
        )
        columns[signal] = Columns(values, labels)
    spec = LogSpec(
        file=path,
        format="txt",
        time=SignalSpec(("time",), "s"),
        signals={
            k: SignalSpec((k,), "rad" if k == "q" else "rad/s" if k == "dq" else "N*m")
            for k in ("q", "dq", "tau")
        },
        joint_names=PANDA_JOINTS,
        model="panda",
        time_base=time_base,
        rate=PANDA_RATE,
        repeat_signals=repeat_signals,
        source=str(path),
    )
    time = columns.pop("time")
    meta = {
        "licence": "GPL-3.0 (marcocognetti/FrankaEmikaPandaDynModel); not redistributed by ndob",
        "reference": "Gaz et al., IEEE RA-L 4(4), 2019",
        "repeat_signals": list(repeat_signals),
    }
    return assemble(spec, time, columns, model=model, metadata=meta)


def bundled_ur10(name: str = "link4") -> Path:
    """Path of a UR10 log shipped with ndob (`link4`, `ur-static`, `no_torque`; MIT)."""
    if name not in UR10_FILES:
        raise ConfigError(f"no bundled UR10 log {name!r}; available: {', '.join(UR10_FILES)}")
    return Path(__file__).resolve().parent.parent / "data" / "ur10" / f"{name}.csv"


def load_ur10_ext_observer(
    csv: str | Path, *, time_base: str | None = None, model: Any = None
) -> RobotLog:
    """A UR10 log of ext_observer (25 or 31 columns, no header), τ = K I with `UR10_GAINS`.

    Columns (the data README): t (s), q1..q6 (rad), q̇1..q̇6 (rad/s), I1..I6 (A); the
    31-column files then hold I_des1..6 (A) and τ_des1..6 (N·m), read as `tau_commanded`;
    the 25-column file's last 6 columns are undocumented and ignored. `time_base` (required):
    "stamps" (the log's own absolute clock, about 10 ms, uneven) or "ticks" at 100 Hz.
    """
    time_base = require_policy(time_base, "load_ur10_ext_observer")
    file = Path(csv)
    check_regular(file, "log file")
    with open(file, "rb") as f:
        first = f.readline().decode("utf-8", "replace")
    width = len(first.split(","))
    if width not in (25, 31):
        raise ConfigError(
            f"{file}: {width} columns on the first line; an ext_observer UR10 log has 25 or 31"
        )
    signals = {
        "q": SignalSpec(tuple(range(1, 7)), "rad"),
        "dq": SignalSpec(tuple(range(7, 13)), "rad/s"),
        "tau": SignalSpec(tuple(range(13, 19)), "A", gains=UR10_GAINS),
    }
    if width == 31:
        signals["tau_commanded"] = SignalSpec(tuple(range(25, 31)), "N*m")
    spec = LogSpec(
        file=file,
        format="csv",
        time=SignalSpec((0,), "s"),
        signals=signals,
        joint_names=UR10_JOINTS,
        model="ur10",
        header=False,
        time_base=time_base,
        rate=UR10_RATE,
        repeat_signals=("q", "dq", "tau"),
        source=str(file),
    )
    log = load_log(spec, model=model)
    meta = {
        **log.metadata,
        "licence": "MIT, Copyright (c) 2020 Stanislav Mikhel (ext_observer; ndob/data/ur10/NOTICE)",
    }
    return _with_metadata(log, meta)


def _with_metadata(log: RobotLog, metadata: dict[str, Any]) -> RobotLog:
    from dataclasses import replace

    return replace(log, metadata=metadata)
