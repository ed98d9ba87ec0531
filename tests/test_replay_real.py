"""`ndob replay LOG.toml` on real logs: [log] as a log mapping or a data set's layout, the
time base, [detection] (`ndob.logs.replay_logs`, `ndob.logs.replay_detect`, docs/data.md).

Known answers: a CSV written here reads back to the numbers written, through a mapping file
and through the same mapping inline; a UR10 log reads back as K · I of its raw CSV columns
(numpy's own reading); a contact injected into an exact inverse-dynamics log of the planar
2R arm is found at its time, on its joint, and nowhere else.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ndob.cli import main
from ndob.errors import ConfigError
from ndob.logs import data_dir
from ndob.logs.datasets import UR10_GAINS
from ndob.logs.replay_file import load_replay_file
from ndob.models.planar import planar2r

UR10_DIR = Path(__file__).resolve().parent.parent / "src" / "ndob" / "data" / "ur10"
OBSERVERS = "[observers]\nmomentum = { bandwidth = 50.0 }\n"


def _csv(folder: Path, repeats: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 2-joint CSV at 1 kHz with `repeats` rows that repeat the one before."""
    rows = 40
    t = np.arange(rows) * 1e-3 + 5.0
    q = np.column_stack([np.sin(3 * t), np.cos(2 * t)])
    tau = np.column_stack([1.0 + t, -2.0 * t])
    for k in range(10, 10 + repeats):
        q[k], tau[k] = q[k - 1], tau[k - 1]
    table = np.column_stack([t, q, tau])
    np.savetxt(folder / "arm.csv", table, delimiter=",", header="t,q1,q2,u1,u2", comments="")
    return t, q, tau


MAPPING = """
[log]
file = "arm.csv"
joint_names = ["q1", "q2"]
[time]
column = "t"
base = "stamps"
rate = 1000.0
repeat_signals = ["q", "tau"]
[q]
columns = ["q1", "q2"]
[tau]
columns = ["u1", "u2"]
"""


def _inline(mapping: str) -> str:
    """The mapping's sections as [log.mapping.<section>] tables of a replay file."""
    return (
        mapping.replace("[log]", "[log.mapping.log]")
        .replace("\n[", "\n[log.mapping.")
        .replace("[log.mapping.log.mapping.log]", "[log.mapping.log]")
    )


def test_a_mapping_file_and_the_same_mapping_inline_read_the_numbers_written(tmp_path):
    t, q, tau = _csv(tmp_path)
    (tmp_path / "arm.toml").write_text(MAPPING)
    (tmp_path / "a.toml").write_text(
        '[log]\nmapping = "arm.toml"\n[model]\nname = "planar2r"\n' + OBSERVERS
    )
    (tmp_path / "b.toml").write_text(
        _inline(MAPPING) + '\n[model]\nname = "planar2r"\n' + OBSERVERS
    )
    for name in ("a.toml", "b.toml"):
        spec = load_replay_file(tmp_path / name)
        np.testing.assert_array_equal(spec.log.time, t)
        np.testing.assert_array_equal(spec.log.q, q)
        np.testing.assert_array_equal(spec.log.tau, tau)
        assert spec.log.time_base == "stamps"
        assert spec.model.n_joints == 2


def test_time_base_ticks_merges_the_repeated_rows(tmp_path):
    t, _, _ = _csv(tmp_path, repeats=3)
    (tmp_path / "arm.toml").write_text(MAPPING)
    (tmp_path / "r.toml").write_text(
        '[log]\nmapping = "arm.toml"\ntime_base = "ticks"\n[model]\nname = "planar2r"\n' + OBSERVERS
    )
    log = load_replay_file(tmp_path / "r.toml").log
    assert log.time_base == "ticks"
    assert log.n_samples == t.size - 3
    assert log.metadata["repeats_merged"] == 3


def test_the_bundled_ur10_layout_reads_drive_gains_times_currents():
    spec = load_replay_file(UR10_DIR / "contacts.toml")
    raw = np.loadtxt(UR10_DIR / "link4.csv", delimiter=",")
    np.testing.assert_array_equal(spec.log.time, raw[:, 0])
    np.testing.assert_array_equal(spec.log.q, raw[:, 1:7])
    np.testing.assert_array_equal(spec.log.tau, raw[:, 13:19] * np.array(UR10_GAINS))
    assert spec.model.name == "ur10" and spec.model.joint_names == spec.log.joint_names
    (static,) = spec.calibration.values()
    assert static.n_samples == 4259


def test_a_data_set_log_declares_its_model(tmp_path):
    (tmp_path / "r.toml").write_text(
        '[log]\ndataset = "ur10_ext_observer"\nbundled = "no_torque"\ntime_base = "stamps"\n'
        + OBSERVERS
    )
    spec = load_replay_file(tmp_path / "r.toml")
    assert spec.model.name == "ur10" and spec.log.n_samples == 531


@pytest.mark.skipif(
    not (data_dir() / "panda_excitation").is_dir(),
    reason=f"the Panda log (GPL-3.0, not shipped) is not in {data_dir() / 'panda_excitation'}",
)
def test_the_panda_layout_with_either_time_base(tmp_path):
    for base in ("stamps", "ticks"):
        (tmp_path / f"{base}.toml").write_text(
            f'[log]\ndataset = "panda_excitation"\nfolder = "{data_dir() / "panda_excitation"}"\n'
            f'time_base = "{base}"\n' + OBSERVERS
        )
    stamps = load_replay_file(tmp_path / "stamps.toml").log
    ticks = load_replay_file(tmp_path / "ticks.toml").log
    assert stamps.n_samples == 20544  # the data README's row count
    assert ticks.n_samples == 20544 - ticks.metadata["repeats_merged"]
    np.testing.assert_array_equal(np.unique(np.round(np.diff(ticks.time) * 1e3)) >= 1.0, True)


@pytest.mark.parametrize(
    ("log", "match"),
    [
        ('mapping = "arm.toml"\ncolour = 1', "unknown key 'colour'"),
        (
            'mapping = "arm.toml"\nperiod = 0.001',
            "'period' does not apply to a log given by mapping",
        ),
        ('mapping = "arm.toml"\ndataset = "panda_excitation"', "either mapping or dataset"),
        ('dataset = "kuka"', "dataset must be one of panda_excitation, ur10_ext_observer"),
        ('dataset = "ur10_ext_observer"', "give one of file .* or bundled"),
        ('dataset = "ur10_ext_observer"\nbundled = "link5"', "no bundled UR10 log 'link5'"),
        ('mapping = "arm.toml"\ntime_base = "gps"', "time_base must be one of stamps, ticks"),
        ('time_base = "ticks"', "name the log with one of mapping"),
        ("mapping = 3", "mapping must be a mapping file's path or an inline table"),
    ],
)
def test_bad_log_tables_are_refused_naming_the_key(tmp_path, log, match):
    _csv(tmp_path)
    (tmp_path / "arm.toml").write_text(MAPPING)
    (tmp_path / "r.toml").write_text(f'[log]\n{log}\n[model]\nname = "planar2r"\n' + OBSERVERS)
    with pytest.raises(ConfigError, match=match):
        load_replay_file(tmp_path / "r.toml")


def test_ticks_without_a_rate_in_the_mapping_is_refused(tmp_path):
    _csv(tmp_path)
    (tmp_path / "arm.toml").write_text(MAPPING.replace("rate = 1000.0\n", ""))
    (tmp_path / "r.toml").write_text(
        '[log]\nmapping = "arm.toml"\ntime_base = "ticks"\n[model]\nname = "planar2r"\n' + OBSERVERS
    )
    with pytest.raises(ConfigError, match=r"time_base = 'ticks' needs the robot's rate"):
        load_replay_file(tmp_path / "r.toml")


@pytest.mark.parametrize(
    ("detection", "match"),
    [
        ("first_seconds = 1.0\nwindow = 2", "unknown key 'window'"),
        ("joints = [3]", r"joints must be a list of joints 1\.\.2"),
        ('observers = ["tde"]', "observers names 'tde', not one of"),
        ("margin = 1.5", "exactly one of the two"),
        ('first_seconds = 1.0\n[[detection.calibration]]\nfile = "cal.npz"', "exactly one"),
    ],
)
def test_bad_detection_sections_are_refused_naming_the_key(tmp_path, detection, match):
    _csv(tmp_path)
    (tmp_path / "arm.toml").write_text(MAPPING)
    (tmp_path / "r.toml").write_text(
        '[log]\nmapping = "arm.toml"\n[model]\nname = "planar2r"\n'
        + OBSERVERS
        + f"[detection]\n{detection}\n"
    )
    with pytest.raises(ConfigError, match=match):
        load_replay_file(tmp_path / "r.toml")


# --- a contact with a known time, joint and size ------------------------------------------


def _inverse_dynamics_log(path: Path, contact: bool, seed: int) -> None:
    """q = a sinusoid, τ = M q̈ + C q̇ + G − τ_d exactly (the observer's τ_d convention) plus
    0.02 N·m of noise; τ_d = 5 N·m on joint 2 over [1.0, 1.5) s when `contact`."""
    model = planar2r()
    t = np.arange(2501) * 1e-3
    w = np.array([1.3, 2.1])
    q = np.column_stack([0.4 * np.sin(w[0] * t), 0.3 * np.sin(w[1] * t) + 0.5])
    dq = np.column_stack([0.4 * w[0] * np.cos(w[0] * t), 0.3 * w[1] * np.cos(w[1] * t)])
    ddq = np.column_stack(
        [-0.4 * w[0] ** 2 * np.sin(w[0] * t), -0.3 * w[1] ** 2 * np.sin(w[1] * t)]
    )
    tau = np.array(
        [
            model.mass_matrix(a) @ c + model.bias_forces(a, b)
            for a, b, c in zip(q, dq, ddq, strict=True)
        ]
    )
    if contact:
        tau[(t >= 1.0) & (t < 1.5), 1] -= 5.0
    tau += np.random.default_rng(seed).normal(0.0, 0.02, tau.shape)
    names = np.array(model.joint_names)
    np.savez(path, time=t, q=q, dq=dq, tau=tau, joint_names=names)


def test_a_contact_injected_into_a_log_is_found_at_its_time_on_its_joint(tmp_path):
    _inverse_dynamics_log(tmp_path / "run.npz", True, 1)
    _inverse_dynamics_log(tmp_path / "cal.npz", False, 2)
    (tmp_path / "r.toml").write_text(
        '[log]\nfile = "run.npz"\nperiod = 0.001\n[model]\nname = "planar2r"\n'
        + OBSERVERS
        + '[detection]\nhold_off = 0.2\n[[detection.calibration]]\nfile = "cal.npz"\n'
    )
    out = tmp_path / "out"
    assert main(["replay", str(tmp_path / "r.toml"), "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    table = report.split("| contact |", 1)[1].splitlines()[2:]
    rows = [r.split("|")[1:-1] for r in table if r.startswith("| ")]
    assert len(rows) == 1, report
    start, end, joints = float(rows[0][1]), float(rows[0][2]), rows[0][3].strip()
    theta = float(report.split("thresholds (quantile): ", 1)[1].split(",")[1].split(";")[0])
    # A first-order filter of τ_d at ω = 50 rad/s: τ̂ rises as 5(1 − e^{−ω(t−1)}), crossing θ
    # at 1 + ln(5/(5 − θ))/ω; after the contact it decays as 5 e^{−ω(t−1.5)}, below θ at
    # 1.5 + ln(5/θ)/ω (the noise and the sampling move each by a few ms).
    assert 0.0 < theta < 0.5
    assert start == pytest.approx(1.0 + np.log(5.0 / (5.0 - theta)) / 50.0, abs=3e-3)
    assert end == pytest.approx(1.5 + np.log(5.0 / theta) / 50.0, abs=1e-2)
    assert joints == "2"
    assert "cal.npz: 0 false alarms" in report
    assert (out / "figures" / "contacts.png").is_file()


def test_every_python_block_of_docs_data_md_runs(capsys):
    """The chapter's examples, in order, in one namespace (a block may use an earlier one's
    names); the Panda block needs the GPL data, absent from a fresh clone."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "data.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    assert len(blocks) >= 5
    namespace: dict[str, object] = {}
    have_panda = (data_dir() / "panda_excitation").is_dir()
    for block in blocks:
        if "load_panda_excitation" in block and not have_panda:
            continue
        exec(compile(block, "docs/data.md", "exec"), namespace)
    out = capsys.readouterr().out
    assert "1896 ('shoulder_pan_joint', 'shoulder_lift_joint')" in out


@pytest.mark.parametrize(
    ("detection", "match"),
    [
        ("first_seconds = 1.0\nmargin = -1.0", r"margin.*> 0"),
        ('first_seconds = 1.0\nmethod = "median"', "method"),
        ("first_seconds = 1.0\nhold_off = 'long'", "hold_off"),
    ],
)
def test_detection_values_follow_the_field_rules(tmp_path, detection, match):
    _csv(tmp_path)
    (tmp_path / "arm.toml").write_text(MAPPING)
    (tmp_path / "r.toml").write_text(
        '[log]\nmapping = "arm.toml"\n[model]\nname = "planar2r"\n'
        + OBSERVERS
        + f"[detection]\n{detection}\n"
    )
    with pytest.raises(ConfigError, match=match):
        load_replay_file(tmp_path / "r.toml")
