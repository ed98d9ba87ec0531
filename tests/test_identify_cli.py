"""The filter on a ticks log with gaps, and `ndob identify` end to end on a synthetic log
written as CSV + mapping TOML (`docs/data.md`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import fuzz_support as fz
from identify_support import RATE, gappy_ticks, write_log
from ndob.errors import ConfigError
from ndob.identify.filtering import FilterSpec, prepare
from ndob.logs import RobotLog


def test_filter_reads_a_known_motion_through_gaps():
    """q = A sin(2π f t) at 0.7 Hz sampled at 1 kHz with skipped ticks: the 10 Hz zero-phase
    filter and the central difference give q̈ = −A (2πf)² sin(2πf t) within 0.2 % of its
    amplitude, and only the logged samples come back, less the default edge trim (3/f_c)."""
    ticks = gappy_ticks(6000, 0)
    t = ticks / RATE
    w = 2 * np.pi * 0.7
    amp = np.array([0.5, 1.0])
    q = amp * np.sin(w * t)[:, None]
    dq = amp * w * np.cos(w * t)[:, None]
    log = RobotLog(t, q, q.copy(), ("a", "b"), dq=dq, period=1 / RATE, time_base="ticks")
    signals = prepare(log, FilterSpec(10.0))
    kept = (t >= 0.3 - 1e-12) & (t <= t[-1] - 0.3 + 1e-12)
    assert np.array_equal(signals.time, t[kept])
    assert signals.info["grid_points"] == 6000
    assert signals.info["interpolated_points"] == 6000 - ticks.size
    expected = -amp * w**2 * np.sin(w * signals.time)[:, None]
    error = np.abs(signals.ddq - expected).max(axis=0)
    assert np.all(error < 2e-3 * amp * w**2)
    assert np.abs(signals.q - q[kept]).max() < 1e-4
    untrimmed = prepare(log, FilterSpec(10.0, trim=0.0))
    assert untrimmed.n_samples == log.n_samples


def test_filter_refuses_a_cutoff_above_nyquist():
    t = np.arange(200) / 100.0
    z = np.zeros((200, 1))
    log = RobotLog(t, z, z, ("a",), dq=z, period=0.01)
    with pytest.raises(ConfigError, match="Nyquist"):
        prepare(log, FilterSpec(60.0))
    with pytest.raises(ConfigError, match="cutoff must be > 0"):
        FilterSpec(0.0)


def identify_doc(changes: dict | None = None) -> dict:
    """The synthetic log's identify file; `changes`: section → {key: value} (None deletes
    the key), or section → None (deletes the section)."""
    doc = {
        "log": {"mapping": "map.toml", "time_base": "ticks"},
        "model": {"name": "panda"},
        "split": {"fraction": 0.7, "fit": "before", "reverse": True},
        "filter": {"cutoff": 15.0, "sweep": [10.0, 15.0]},
        "friction": {"forms": ["viscous_coulomb", "sigmoid"]},
    }
    for section, values in (changes or {}).items():
        if values is None:
            doc.pop(section, None)
            continue
        table = doc.setdefault(section, {})
        for key, value in values.items():
            if value is None:
                table.pop(key, None)
            else:
                table[key] = value
    return doc


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("identify")
    truth = write_log(root)
    (root / "identify.toml").write_text(fz.dumps(identify_doc()))
    res = fz.call_main(["identify", root / "identify.toml", "--out", root / "out"], limit=600)
    return root, truth, res


def test_cli_end_to_end_writes_every_output(synthetic):
    root, _, res = synthetic
    assert res.exc is None and res.code == 0, res.brief()
    out = root / "out"
    for name in (
        "report.md",
        "model.urdf",
        "friction.toml",
        "parameters.parquet",
        "base_parameters.parquet",
        "residuals.parquet",
        "torques.parquet",
        "figures/torques.png",
        "figures/filter.png",
    ):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    for text in (
        "## Residuals",
        "Reversed (both ways round)",
        "## Filter effect",
        "## Consistency check",
        "time base `ticks`",
        "cutoff 15 Hz",
    ):
        assert text in report, text
    assert "held-out RMS residual" in res.stdout


def test_cli_model_explains_the_held_out_torque(synthetic):
    """On the held-out 30 %, the identified model's residual is a small fraction of the
    URDF's (whose bodies are off by up to 20 % and which has no friction)."""
    root, _, _ = synthetic
    frame = pd.read_parquet(root / "out" / "residuals.parquet")
    held = frame[(frame["fit"] == "main") & (frame["part"] == "held-out")]
    ours = held[held["model"] == "viscous_coulomb"].set_index("joint")["rms"]
    prior = held[held["model"] == "prior model"].set_index("joint")["rms"]
    assert np.all(ours < 0.15 * prior)


def test_cli_outputs_load_back_as_the_identified_model(synthetic):
    """model.urdf + friction.toml load into a PinocchioModel whose rnea + friction
    reproduces torques.parquet's prediction (what the report compared with τ)."""
    import pinocchio as pin

    from ndob.identify.tables import load_identified, read_friction

    root, _, _ = synthetic
    out = root / "out"
    model = load_identified(out / "model.urdf")
    table = read_friction(out / "friction.toml").tables["viscous_coulomb"]
    params = pd.read_parquet(out / "parameters.parquet").set_index("parameter")["identified"]
    assert np.isclose(model.pin_model.inertias[3].mass, params["panda_link3.m"], rtol=1e-14)
    torques = pd.read_parquet(out / "torques.parquet")
    assert set(torques["part"]) == {"fit", "held-out"}
    # rnea of the loaded model at the logged filtered states: rebuild them from the log
    from ndob.identify.filtering import prepare
    from ndob.logs import load_log

    signals = prepare(load_log(root / "map.toml"), FilterSpec(15.0))
    pm = model.pin_model
    data = pm.createData()
    k = np.arange(0, signals.n_samples, 211)
    rnea = np.stack([pin.rnea(pm, data, signals.q[i], signals.dq[i], signals.ddq[i]) for i in k])
    predicted = rnea + table.torque(signals.dq[k])
    columns = [f"tau_predicted.viscous_coulomb.panda_joint{j}" for j in range(1, 8)]
    assert np.abs(predicted - torques[columns].to_numpy()[k]).max() < 1e-9


def _refused(root, doc, *needles):
    (root / "identify.toml").write_text(fz.dumps(doc))
    res = fz.call_main(["identify", root / "identify.toml", "--out", root / "bad_out"])
    assert not fz.one_line_problems(res), res.brief()
    message = fz.message(res)
    for needle in needles:
        assert needle in message, message
    return message


@pytest.mark.parametrize(
    ("changes", "needles"),
    [
        ({"log": {"time_base": None}}, ("time_base is required",)),
        ({"filter": None}, ("section [filter] is required",)),
        ({"split": {"stride": 2}}, ("unknown key 'stride'",)),
        ({"filter": {"cutoff": 800.0}}, ("Nyquist",)),
        ({"split": {"fraction": None, "at": 60.0}}, ("outside the log",)),
        ({"split": {"at": 2.0}}, ("exactly one of at",)),
        ({"friction": {"forms": ["lugre"]}}, ("forms must name",)),
        ({"consistency": {"solver": "mosek"}}, ("solver", "clarabel")),
        ({"model": {"name": "scara"}}, ("Pinocchio model",)),
        ({"model": {"name": "nonexistent_robot"}}, ("unknown robot",)),
        ({"identify": {"min_motion": 10.0}}, ("never move",)),
    ],
)
def test_cli_refuses_bad_files_in_one_line(tmp_path, changes, needles):
    write_log(tmp_path, seconds=3.0)
    doc = (
        identify_doc({**{"filter": {"sweep": []}}, **changes})
        if "filter" not in changes
        else identify_doc(changes)
    )
    _refused(tmp_path, doc, *needles)


def test_cli_refuses_a_missing_file(tmp_path):
    res = fz.call_main(["identify", tmp_path / "absent.toml", "--out", tmp_path / "o"])
    assert not fz.one_line_problems(res)
    assert "does not exist" in fz.message(res)


def test_identify_help_reads_like_the_docs():
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "ndob.cli", "identify", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0 and "usage: ndob identify" in proc.stdout
    assert "--out" in proc.stdout and "docs/identification.md" in proc.stdout
