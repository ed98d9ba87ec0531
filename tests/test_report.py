"""The report and metrics.json: Theorem 1's wording, and the erratum check with each case's
own gains (NOTES.md §1 gives the one-joint eigenvalues independently)."""

from __future__ import annotations

import json

import pytest

from ndob.cli import main
from ndob.scenario import bundled_scenario


@pytest.fixture(scope="module")
def study(tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("report")
    text = bundled_scenario("paper_scara").read_text().replace("duration = 20.0", "duration = 0.2")
    text = text.replace(
        '[cases.dob_printed_sign]\nobserver = "paper"',
        '[cases.dob_printed_sign]\nobserver = "paper"\nkv = 12.0',
    )
    text = text.replace(
        'coupling_sign = "printed"\ndiscretization = "euler"            # or "implicit": stable for any alpha and tiny inertias\n',
        'coupling_sign = "printed"\ndiscretization = "euler"\n',
    )
    text = text.replace(
        "bandwidth = 0.0                     # rad/s; > 0 sets alpha = bandwidth * lambda_max(M(0)) (matched tuning)\nkp = []\nkv = []\n\n[cases.dob_printed_sign]",
        "bandwidth = 0.0\nkp = []\nkv = []\n\n[cases.dob_printed_sign]",
    )
    text = text.replace(
        "bandwidth = 0.0                     # rad/s; > 0 sets alpha = bandwidth * lambda_max(M(0)) (matched tuning)\nkp = []\nkv = []",
        "bandwidth = 0.0\nkp = []",
    )
    scenario = folder / "paper.toml"
    scenario.write_text(text)
    out = folder / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    return out


def test_theorem1_wording_says_not_when_the_condition_fails(study) -> None:  # type: ignore[no-untyped-def]
    report = (study / "report.md").read_text()
    assert (
        "**fails**: K_p + γK_v − γ²I > 0 (λ_min = -24), so V is **not** positive definite" in report
    )
    for line in report.splitlines():
        if "so V is" in line:
            assert ("**fails**" in line) == ("**not** positive definite" in line), line
    assert "holds: K_p + γK_v − γ²I > 0 (λ_min = 36), so V is positive definite" in report


def test_erratum_eigenvalues_use_the_case_gains_and_are_in_metrics(study) -> None:  # type: ignore[no-untyped-def]
    metrics = json.loads((study / "metrics.json").read_text())
    printed = metrics["theorem1"]["dob_printed_sign"]
    assert printed["kv"] == 12.0
    spectral = printed["one_joint_spectral_abscissa"]
    # NOTES.md §1: +0.06 (printed) and −3.12 (corrected) at K_v = 12, inertia 0.06.
    assert round(spectral["printed"], 3) == 0.064 and round(spectral["corrected"], 3) == -3.117
    dob = metrics["theorem1"]["dob"]["one_joint_spectral_abscissa"]
    assert round(dob["printed"], 2) == 0.15 and round(dob["corrected"], 2) == -3.82
    report = (study / "report.md").read_text()
    assert "+0.064 s⁻¹ with the printed sign and -3.117 s⁻¹ with the corrected one" in report


def test_plot_decimation_keeps_every_extreme_and_the_time_order() -> None:
    """A decimated line keeps each bucket's min and max, so peaks and square-wave edges
    survive; short lines are drawn untouched."""
    import numpy as np

    from ndob.io.figures import decimated

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 20.0, 80_001)
    y = np.sign(np.sin(t)) + 0.01 * rng.standard_normal(t.size)
    y[12_345] = 7.0  # one spike
    td, yd = decimated(t, y, points=2000)
    assert td.size == 2000
    assert np.all(np.diff(td) >= 0.0)
    assert yd.max() == y.max() and yd.min() == y.min()
    # every bucket's extremes are present
    edges = np.linspace(0, t.size, 1001).astype(int)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        inside = (td >= t[a]) & (td <= t[b - 1])
        assert yd[inside].max() == y[a:b].max()
        assert yd[inside].min() == y[a:b].min()
    short_t, short_y = decimated(t[:100], y[:100])
    assert np.array_equal(short_t, t[:100]) and np.array_equal(short_y, y[:100])
