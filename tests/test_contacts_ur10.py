"""The bundled UR10 contacts example (`src/ndob/data/ur10/contacts.toml`, docs/data.md).

It runs from the package alone (the logs ship with ndob, MIT); its thresholds are the
quantile rule computed here with numpy on the rest log's τ̂; every reported contact starts
where, in the τ̂ table it wrote, a watched joint first exceeds its threshold; and the two
contacts that show in the measured currents (a bump on joints 1-3 at about 3.7 s and 9.8 s,
read off the plot of link4.csv's τ = K I, docs/figures/ur10_contacts.png) are found.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ndob.cli import main
from ndob.logs import bundled_ur10, load_ur10_ext_observer
from ndob.logs.replay import replay
from ndob.models import load

EXAMPLE = (
    Path(__file__).resolve().parent.parent / "src" / "ndob" / "data" / "ur10" / "contacts.toml"
)
JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")


@pytest.fixture(scope="module")
def run(tmp_path_factory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("ur10")
    assert main(["replay", str(EXAMPLE), "--out", str(out)]) == 0
    return out, (out / "report.md").read_text()


def _section(report: str, observer: str) -> str:
    return report.split("# Detection", 1)[1].split(f"## {observer}\n", 1)[1].split("\n## ", 1)[0]


def _thresholds(section: str) -> np.ndarray:
    text = section.split("thresholds (quantile): ", 1)[1].split(";", 1)[0]
    return np.array([float(x) for x in text.split(",")])


def _contacts(section: str) -> list[tuple[float, float, str]]:
    rows = [
        r.split("|")[1:-1] for r in section.splitlines() if r.startswith("| ") and r[2].isdigit()
    ]
    return [(float(r[1]), float(r[2]), r[3].strip()) for r in rows]


def test_the_example_writes_its_report_tables_and_figures(run) -> None:  # type: ignore[no-untyped-def]
    out, report = run
    for name in ("tau_hat.parquet", "tau_hat.csv", "figures/contacts.png", "figures/torques.png"):
        assert (out / name).is_file(), name
    assert "calibration log ur-static.csv: 0 false alarms" in report


def test_thresholds_are_the_margin_times_the_rest_logs_quantile(run) -> None:  # type: ignore[no-untyped-def]
    _, report = run
    model = load("ur10")
    rest = load_ur10_ext_observer(bundled_ur10("ur-static"), time_base="stamps", model=model)
    est = replay(rest, model, ["momentum"], bandwidth=20.0).tau_hat["momentum"][:, :3]
    expected = 1.1 * np.quantile(np.abs(est), 0.999, axis=0)
    np.testing.assert_allclose(_thresholds(_section(report, "momentum")), expected, rtol=1e-3)


@pytest.mark.parametrize("observer", ["momentum", "paper"])
def test_each_contact_starts_where_a_watched_joint_first_exceeds(run, observer) -> None:  # type: ignore[no-untyped-def]
    out, report = run
    section = _section(report, observer)
    theta = _thresholds(section)
    table = pd.read_csv(out / "tau_hat.csv")
    t = table["t"].to_numpy() - table["t"].iloc[0]
    est = np.column_stack([table[f"tau_hat.{observer}[{j}]"] for j in JOINTS])
    over = (np.abs(est) > theta).any(axis=1)
    contacts = _contacts(section)
    assert contacts
    for start, end, joints in contacts:
        k = int(np.argmin(np.abs(t - start)))
        assert abs(t[k] - start) < 1e-3 and over[k] and not over[k - 1]
        assert end >= start
        for j in (int(x) for x in joints.split(",")):
            window = (t >= start - 1e-9) & (t <= end + 1e-9)
            assert (np.abs(est[window, j - 1]) > theta[j - 1]).any()


def test_the_two_contacts_seen_in_the_currents_are_found(run) -> None:  # type: ignore[no-untyped-def]
    _, report = run
    for observer in ("momentum", "paper"):
        starts = [c[0] for c in _contacts(_section(report, observer))]
        assert any(3.3 < s < 4.3 for s in starts), (observer, starts)
        assert any(9.4 < s < 10.3 for s in starts), (observer, starts)
