"""Shared fixtures: the paper's scenario objects and a tiny one-joint model for tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
from ndob.models import JointKind, Scara
from ndob.observers import PaperObserver
from ndob.references import SquareWave


@pytest.fixture(autouse=True, scope="session")
def _mujoco_log_in_a_temporary_folder(tmp_path_factory):  # type: ignore[no-untyped-def]
    """MuJoCo writes its warnings (a diverging test plant's "Nan, Inf or huge value in
    QACC") to MUJOCO_LOG.TXT in the working directory; keep them in the session's
    temporary folder instead, through MuJoCo's own warning callback."""
    import mujoco

    log = tmp_path_factory.mktemp("mujoco") / "MUJOCO_LOG.TXT"
    previous = mujoco.get_mju_user_warning()

    def write(message: str) -> None:
        with open(log, "a", encoding="utf-8") as f:
            f.write(message + "\n")

    mujoco.set_mju_user_warning(write)
    yield log
    mujoco.set_mju_user_warning(previous)


@dataclass(frozen=True)
class Rotor:
    """A one-joint horizontal rotor of inertia `inertia`: M = inertia, C = 0, G = 0.

    Written here, independently of ndob's models, as the simplest case of eq. (1).
    """

    inertia: float = 0.06
    name: str = "rotor"

    n_joints = 1
    joint_kinds = (JointKind.REVOLUTE,)
    joint_names = ("q1",)

    def mass_matrix(self, q):
        return np.array([[self.inertia]])

    def coriolis_matrix(self, q, dq):
        return np.zeros((1, 1))

    def gravity(self, q):
        return np.zeros(1)

    def bias_forces(self, q, dq):
        return np.zeros(1)

    def jacobian(self, q):
        jac = np.zeros((6, 1))
        jac[5, 0] = 1.0
        return jac

    def tool_pose(self, q):
        return np.eye(4)


@pytest.fixture
def rotor() -> Rotor:
    return Rotor()


def paper_disturbance(smooth_epsilon: float | None = None) -> DisturbanceSum:
    return DisturbanceSum(
        (
            StribeckFriction(smooth_epsilon=smooth_epsilon),
            EndEffectorWrench.payload((10.0, 5.0), (7.0,)),
        )
    )


def paper_reference() -> SquareWave:
    return SquareWave.create([0.5, 0.5, 0.1, 0.5], 10.0)


def paper_controller(observer: str = "corrected") -> DisturbanceCompensated:
    model = Scara()
    law = ComputedTorque.create(model, 16.0, 6.0)
    if observer == "none":
        return DisturbanceCompensated.without_observer(law)
    return DisturbanceCompensated(law, PaperObserver(model, 10.0, 10.0, observer))  # type: ignore[arg-type]


# ---- fuzz suite (tests/fuzz_support.py): a folder for the examples, counts at the end ----


@pytest.fixture(scope="session")
def fuzz_dir(tmp_path_factory):
    """Where fuzz examples run (one sub-folder each, removed when the example passes)."""
    import fuzz_support

    fuzz_support.SUMMARY_PATH[:] = [tmp_path_factory.getbasetemp() / "fuzz_summary.json"]
    return tmp_path_factory.mktemp("fuzz")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Outcome counts of the fuzz suite (ran / refused / failed, distinct inputs)."""
    import sys

    support = sys.modules.get("fuzz_support")
    if support is not None:
        factory = getattr(config, "_tmp_path_factory", None)
        support.write_summary(terminalreporter, factory.getbasetemp() if factory else None)
