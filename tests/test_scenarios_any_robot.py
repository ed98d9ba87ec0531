"""Issue 3's scenarios on robots other than the SCARA, shortened, and the SCARA on MuJoCo.

Each runs `ctc` against `dob` under Stribeck friction, a payload picked up at 3 s and a
plant 10 % heavier than the controller's model, with a sinusoidal reference. Shortened to
4 s here (the bundled files run 10 s); the observer must lower the summed RMS tracking error
by at least 5×.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ndob.analysis import compute_metrics
from ndob.controllers import check_theorem1
from ndob.scenario import bundled_scenario, load_scenario, run_case


@pytest.mark.parametrize("name", ["puma560_payload", "stanford_payload", "panda_payload"])
def test_observer_lowers_rms_error_five_fold(name):
    sc = load_scenario(bundled_scenario(name))
    sc = replace(sc, simulation=replace(sc.simulation, duration=4.0))
    kp, kv = sc.gains("dob")
    dob = sc.cases["dob"].observer.keys
    assert check_theorem1(kp, kv, dob["alpha"], dob["gamma"], n_joints=6, warn=False).all_hold
    assert sc.plant.mass_scale == 1.1 and sc.controller.mass_scale == 1.0
    rms = {}
    for case in ("ctc", "dob"):
        result = run_case(sc, case)
        assert not result.diverged, result.error
        rms[case] = np.array(compute_metrics(result).rms_error)
    assert rms["ctc"].sum() >= 5 * rms["dob"].sum()


def test_scara_on_mujoco_reaches_the_same_conclusion():
    sc = load_scenario(bundled_scenario("scara_mujoco"))
    # one square-wave period, payload switch included
    sc = replace(sc, simulation=replace(sc.simulation, duration=10.0))
    sse = {c: np.array(compute_metrics(run_case(sc, c)).steady_state_error) for c in ("ctc", "dob")}
    assert sse["ctc"][2] >= 10 * sse["dob"][2]
    assert sse["ctc"].sum() >= 3 * sse["dob"].sum()
