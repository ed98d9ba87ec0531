"""The benchmarks' hand-written SCARA loop (benchmarks/handwritten_scara.py) is the loop that
`ndob.simulate` runs: the same paper scenario, the same trajectory.

The hand-written function repeats ndob's operations in ndob's order, so today the two agree
to the last bit; the bound below leaves room for a harmless reordering on either side (a
sum regrouped changes the last bits, not the 9th decimal) but not for a different loop.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import ndob
from conftest import paper_controller, paper_disturbance, paper_reference
from ndob.models import Scara
from ndob.simulation import RigidBodyPlant, SimulationSettings

_FILE = Path(__file__).resolve().parent.parent / "benchmarks" / "handwritten_scara.py"
SERIES = ("q", "dq", "q_d", "dq_d", "tau", "tau_d", "tau_hat")


def _handwritten():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("handwritten_scara", _FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    # registered by its name, as the benchmark imports it: numba's cache records the module
    # of the loop's globals, and one written from an unregistered module ('<dynamic>') could
    # not be loaded by the next run
    sys.modules.setdefault("handwritten_scara", module)
    spec.loader.exec_module(sys.modules["handwritten_scara"])
    return sys.modules["handwritten_scara"]


@pytest.mark.parametrize("plant_step", [1e-3, 2.5e-4])
def test_handwritten_loop_reproduces_ndob(plant_step: float) -> None:
    # 10 s: the square wave's edge at 5 s and the payload's switch at 7 s are both inside.
    plant = RigidBodyPlant(Scara(), paper_disturbance(), step=plant_step)
    result = ndob.simulate(
        plant, paper_controller(), paper_reference(), SimulationSettings(duration=10.0)
    )
    assert result.metadata["path"] == "compiled"
    run = _handwritten().simulate(plant_step, 10.0)
    assert run.code == 0 and not result.diverged
    np.testing.assert_array_equal(run.t, result.t)
    for name in SERIES:
        ours, theirs = getattr(run, name), getattr(result, name)
        assert ours.shape == theirs.shape, name
        assert np.max(np.abs(ours - theirs)) < 1e-9, name
    # Not a trivial agreement: the arm followed the square wave's edge at 5 s, and the
    # payload lost 5 N at 7 s (friction moves τ_d by less than 1e-3 N over one period).
    assert np.ptp(result.q[:, 0]) > 0.9
    assert result.tau_d[6999, 2] - result.tau_d[7000, 2] == pytest.approx(5.0, abs=1e-3)
