"""The issue's acceptance criteria on `ndob reproduce`, checked on the files it writes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ndob.cli import main


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_outputs_exist(reproduction):
    out, metrics = reproduction
    assert set(metrics["cases"]) == {"ctc", "dob", "dob_printed_sign"}
    for stem in ("fig2_joint_positions", "fig3_disturbances"):
        assert (out / f"{stem}.png").exists() and (out / f"{stem}.svg").exists()
    for case in metrics["cases"]:
        assert (out / "timeseries" / f"{case}.csv").exists()
    report = (out / "report.md").read_text()
    assert "fails**: K_v > γI" in report  # the paper's gains violate Theorem 1 (NOTES §2)
    assert "sign erratum" in report


def test_observer_improves_steady_state(reproduction):
    _, metrics = reproduction
    ctc = np.array(metrics["cases"]["ctc"]["steady_state_error"])
    dob = np.array(metrics["cases"]["dob"]["steady_state_error"])
    assert not metrics["cases"]["dob"]["diverged"]
    assert ctc[2] >= 10 * dob[2]  # q3, the payload joint
    assert ctc.sum() >= 3 * dob.sum()
    # NOTES §6 lists an independent numpy simulation of the same scenario (period 10 s):
    # ctc [0.011, 0.0013, 0.066, 0.091], dob [0.0028, 0.0011, 0.0010, 0.0003].
    np.testing.assert_allclose(ctc, [0.011, 0.0013, 0.066, 0.091], rtol=0.1)
    np.testing.assert_allclose(dob[:3], [0.0028, 0.0011, 0.0010], rtol=0.1)


def test_printed_sign_is_much_worse(reproduction):
    _, metrics = reproduction
    printed = metrics["cases"]["dob_printed_sign"]
    corrected = np.array(metrics["cases"]["dob"]["steady_state_error"])
    if not printed["diverged"]:
        ratio = np.array(printed["steady_state_error"]) / corrected
        assert ratio.max() >= 10
