"""ndob.logs: mapping files, tables, time bases, the two real data sets, bad logs.

Known answers: round trips (arrays → file → load → the same arrays, to the bit), unit
conversions against exact rational arithmetic, a tick clock rebuilt from stamps whose true
ticks are known, and the Panda log's repeat and skip counts against a count made here with
numpy on the raw files.
"""

from __future__ import annotations

import math
import os
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ndob.errors import ConfigError, NdobError, ShapeError
from ndob.logs import (
    bundled_ur10,
    data_dir,
    load_log,
    load_panda_excitation,
    load_ur10_ext_observer,
    read_mapping,
)
from ndob.logs.datasets import UR10_GAINS
from ndob.models import Scara, planar2r

DATA = data_dir()
PANDA = DATA / "panda_excitation"
needs_panda = pytest.mark.skipif(
    not PANDA.is_dir(),
    reason=f"the Panda log (GPL-3.0, not shipped) is not at {PANDA}; set NDOB_DATA_DIR",
)


def _arrays(n_rows=50, n=3, seed=0):
    rng = np.random.default_rng(seed)
    time = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, n_rows))
    return (
        time,
        rng.normal(size=(n_rows, n)),
        rng.normal(size=(n_rows, n)),
        rng.normal(size=(n_rows, n)),
    )


def _write_toml(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _csv_mapping(tmp_path, n=3, extra_time="", q_unit="rad", tau="", joint_names=None):
    names = joint_names or [f"j{k}" for k in range(1, n + 1)]
    return _write_toml(
        tmp_path / "log.toml",
        f"""
[log]
file = "log.csv"
format = "csv"
joint_names = {names!r}

[time]
column = "t"
{extra_time if "base" in extra_time else 'base = "stamps"' + chr(10) + extra_time}

[q]
columns = {[f"q{k}" for k in range(1, n + 1)]!r}
unit = "{q_unit}"

[dq]
columns = {[f"dq{k}" for k in range(1, n + 1)]!r}

[tau]
columns = {[f"tau{k}" for k in range(1, n + 1)]!r}
{tau}
""".replace("'", '"'),
    )


def _write_csv(path, time, q, dq, tau):
    n = q.shape[1]
    frame = {"t": time}
    for name, arr in (("q", q), ("dq", dq), ("tau", tau)):
        for k in range(n):
            frame[f"{name}{k + 1}"] = arr[:, k]
    pd.DataFrame(frame).to_csv(path, index=False)


# --------------------------------------------------------------------------- round trips


def test_csv_round_trip_by_header_names(tmp_path):
    time, q, dq, tau = _arrays()
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    log = load_log(_csv_mapping(tmp_path))
    np.testing.assert_array_equal(log.time, time)
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.dq, dq)
    np.testing.assert_array_equal(log.tau, tau)
    assert log.joint_names == ("j1", "j2", "j3")
    assert log.time_base == "stamps" and log.tau_commanded is None
    assert log.source == str(tmp_path / "log.csv")


def test_csv_without_header_by_index_and_other_delimiter(tmp_path):
    time, q, _, tau = _arrays(n=2)
    table = np.column_stack([tau, time, q])  # columns in an unusual order
    np.savetxt(tmp_path / "raw.txt", table, delimiter=";", fmt="%.17g")
    mapping = {
        "log": {"file": "raw.txt", "header": False, "delimiter": ";", "joint_names": ["a", "b"]},
        "time": {"column": 2, "base": "stamps"},
        "q": {"columns": [3, 4]},
        "tau": {"columns": [0, 1]},
    }
    log = load_log(mapping, base_dir=tmp_path)
    np.testing.assert_array_equal(log.time, time)
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.tau, tau)
    assert log.dq is None


def test_parquet_and_npz_round_trips(tmp_path):
    time, q, dq, tau = _arrays(n=2)
    frame = pd.DataFrame(
        {"time": time, "qa": q[:, 0], "qb": q[:, 1], "ta": tau[:, 0], "tb": tau[:, 1]}
    )
    frame.to_parquet(tmp_path / "log.parquet")
    parquet = load_log(
        {
            "log": {"file": "log.parquet", "format": "parquet", "joint_names": ["a", "b"]},
            "time": {"column": "time", "base": "stamps"},
            "q": {"columns": ["qa", "qb"]},
            "tau": {"columns": [3, 4]},
        },
        base_dir=tmp_path,
    )
    np.testing.assert_array_equal(parquet.q, q)
    np.testing.assert_array_equal(parquet.tau, tau)
    np.testing.assert_array_equal(parquet.time, time)
    np.savez(tmp_path / "log.npz", t=time, q=q, dq=dq, both=np.column_stack([tau, dq]))
    npz = load_log(
        {
            "log": {"file": "log.npz", "format": "npz", "joint_names": ["a", "b"]},
            "time": {"array": "t", "base": "stamps"},
            "q": {"array": "q"},
            "dq": {"array": "dq"},
            "tau": {"array": "both", "columns": [0, 1]},
        },
        base_dir=tmp_path,
    )
    np.testing.assert_array_equal(npz.time, time)
    np.testing.assert_array_equal(npz.q, q)
    np.testing.assert_array_equal(npz.dq, dq)
    np.testing.assert_array_equal(npz.tau, tau)


# --------------------------------------------------------------------------- units


@pytest.mark.parametrize(("unit", "factor"), [("ms", 1000), ("us", 10**6), ("ns", 10**9)])
def test_time_units_convert_exactly(tmp_path, unit, factor):
    """s = value / 10^k, correctly rounded: equal to the exact rational quotient rounded."""
    rng = np.random.default_rng(1)
    stamps = np.cumsum(rng.integers(1, 10**6, 40)).astype(float) + rng.uniform(0, 1, 40).round(3)
    q = rng.normal(size=(40, 1))
    np.savez(tmp_path / "log.npz", t=stamps, q=q, tau=q)
    log = load_log(
        {
            "log": {"file": "log.npz", "format": "npz", "joint_names": ["a"]},
            "time": {"array": "t", "unit": unit, "base": "stamps"},
            "q": {"array": "q"},
            "tau": {"array": "tau"},
        },
        base_dir=tmp_path,
    )
    expected = [float(Fraction(float(s)) / factor) for s in stamps]
    assert log.time.tolist() == expected
    assert log.units["time"] == unit


def test_degrees_and_motor_current_convert_exactly(tmp_path):
    time, _, _, _ = _arrays(n_rows=30, n=2)
    rng = np.random.default_rng(2)
    q_deg = rng.uniform(-170, 170, (30, 2))
    dq_deg = rng.uniform(-90, 90, (30, 2))
    current = rng.normal(size=(30, 2))
    gains = [10.6956, 8.4566]
    np.savez(tmp_path / "log.npz", t=time, q=q_deg, dq=dq_deg, i=current)
    log = load_log(
        {
            "log": {"file": "log.npz", "format": "npz", "joint_names": ["a", "b"]},
            "time": {"array": "t", "base": "stamps"},
            "q": {"array": "q", "unit": "deg"},
            "dq": {"array": "dq", "unit": "deg/s"},
            "tau": {"array": "i", "unit": "A", "gains": gains},
        },
        base_dir=tmp_path,
    )
    assert log.q.tolist() == [[math.radians(v) for v in row] for row in q_deg]
    assert log.dq.tolist() == [[math.radians(v) for v in row] for row in dq_deg]
    # K·I correctly rounded: the exact rational product, rounded once.
    exact = [
        [float(Fraction(i) * Fraction(k)) for i, k in zip(row, gains, strict=True)]
        for row in current
    ]
    assert log.tau.tolist() == exact
    assert log.units == {"time": "s", "q": "deg", "dq": "deg/s", "tau": "A"}
    assert log.metadata["tau_gains"] == gains


# --------------------------------------------------------------------------- time bases


def _ticked_log(seed=3):
    """A robot clock at 1 kHz seen by a jittery logger: (true tick of each kept row, stamps,
    rows, counts). Ticks are dropped, readings repeated, each stamp off by up to 0.3 T (so
    an interval by up to 0.6 T: rounding intervals would miscount; rounding stamps must not)."""
    rng = np.random.default_rng(seed)
    period = 1e-3
    ticks = np.arange(2000)
    dropped = np.sort(rng.choice(np.arange(1, 1999), 150, replace=False))
    kept_ticks = np.setdiff1d(ticks, dropped)
    q = 0.01 * np.cumsum(rng.normal(size=(kept_ticks.size, 2)), axis=0)
    stamps = 5.0 + kept_ticks * period + rng.uniform(-0.3, 0.3, kept_ticks.size) * period
    repeat_after = np.sort(rng.choice(np.arange(kept_ticks.size - 1), 90, replace=False))
    rows = []
    times = []
    for k in range(kept_ticks.size):
        rows.append(q[k])
        times.append(stamps[k])
        if k in set(repeat_after):
            # the logger reads the same state again a little later (still before the next tick)
            rows.append(q[k])
            times.append(stamps[k] + 0.1 * period)
    # runs of dropped ticks: intervals with m ≥ 2 between kept readings
    gaps = np.diff(kept_ticks)
    counts = {
        "repeats_merged": 90,
        "ticks_skipped": int((gaps - 1).sum()),
        "skip_events": int((gaps > 1).sum()),
    }
    return kept_ticks, np.array(times), np.array(rows), counts, period


def test_ticks_rebuild_the_robot_clock(tmp_path):
    kept_ticks, stamps, q, counts, period = _ticked_log()
    np.savez(tmp_path / "log.npz", t=stamps, q=q)
    log = load_log(
        {
            "log": {"file": "log.npz", "format": "npz", "joint_names": ["a", "b"]},
            "time": {"array": "t", "base": "ticks", "rate": 1000.0, "repeat_signals": ["q"]},
            "q": {"array": "q"},
            "tau": {"array": "q"},
        },
        base_dir=tmp_path,
    )
    assert log.time_base == "ticks" and log.period == period
    # t_k = s_0 + T × (tick index), the tick index counted from the first row
    np.testing.assert_array_equal(log.time, stamps[0] + period * (kept_ticks - kept_ticks[0]))
    for key, value in counts.items():
        assert log.metadata[key] == value, key
    assert log.metadata["ticks_pushed"] == 0
    assert log.n_samples == kept_ticks.size


def test_stamps_refuse_the_first_row_not_later(tmp_path):
    time, q, dq, tau = _arrays()
    time[17] = time[16]
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    with pytest.raises(ShapeError, match=r"log\.csv.*'t'.*row 17"):
        load_log(_csv_mapping(tmp_path))


def test_ticks_never_divide_by_a_zero_interval(tmp_path):
    """Identical rows at the same stamp merge; a distinct row that rounds onto the tick of
    the one before is moved to the next tick."""
    time = np.array([0.0, 0.0, 0.001, 0.0012, 0.003])
    q = np.array([[0.0], [0.0], [1.0], [2.0], [3.0]])
    np.savez(tmp_path / "log.npz", t=time, q=q)
    log = load_log(
        {
            "log": {"file": "log.npz", "format": "npz", "joint_names": ["a"]},
            "time": {"array": "t", "base": "ticks", "rate": 1000.0, "repeat_signals": ["q"]},
            "q": {"array": "q"},
            "tau": {"array": "q"},
        },
        base_dir=tmp_path,
    )
    np.testing.assert_array_equal(log.time, [0.0, 0.001, 0.002, 0.003])
    assert log.metadata["repeats_merged"] == 1
    assert log.metadata["ticks_pushed"] == 1
    assert log.metadata["ticks_skipped"] == 0


# --------------------------------------------------------------------------- the model


def test_columns_are_put_in_the_model_order_by_name(tmp_path):
    time, q, dq, tau = _arrays(n=4)
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    mapping = _csv_mapping(tmp_path, n=4, joint_names=["q3", "q1", "q4", "q2"])
    log = load_log(mapping, model=Scara())
    assert log.joint_names == ("q1", "q2", "q3", "q4")
    np.testing.assert_array_equal(log.q, q[:, [1, 3, 0, 2]])
    np.testing.assert_array_equal(log.tau, tau[:, [1, 3, 0, 2]])
    assert log.metadata["reordered_from"] == ["q3", "q1", "q4", "q2"]


def test_names_and_counts_that_do_not_match_the_model(tmp_path):
    time, q, dq, tau = _arrays(n=2)
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    with pytest.raises(ShapeError, match=r"log\.csv.*'elbow' is not a joint of the model"):
        load_log(_csv_mapping(tmp_path, n=2, joint_names=["q1", "elbow"]), model=planar2r())
    with pytest.raises(ShapeError, match=r"log\.csv.*2 joints but the model.*4"):
        load_log(_csv_mapping(tmp_path, n=2), model=Scara())


def test_angles_that_look_like_degrees_are_refused(tmp_path):
    time, q, dq, tau = _arrays(n=4)
    q[:, 1] *= 1.0
    q[25, 1] = 95.0  # degrees in a rad column
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    with pytest.raises(ConfigError, match=r"log\.toml|log\.csv") as err:
        load_log(_csv_mapping(tmp_path, n=4))
    assert "'q2'" in str(err.value) and "row 25" in str(err.value) and "unit" in str(err.value)
    # the same column on the SCARA's prismatic joint 3 (m) is not an angle
    q[25, 1], q[25, 2] = 0.0, 95.0
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    names = ["q1", "q2", "q3", "q4"]
    mapping = _csv_mapping(tmp_path, n=4, joint_names=names)
    assert load_log(mapping, model=Scara()).q[25, 2] == 95.0
    with pytest.raises(ConfigError, match="prismatic"):
        load_log(_csv_mapping(tmp_path, n=4, q_unit="deg", joint_names=names), model=Scara())


# --------------------------------------------------------------------------- bad logs


def test_nan_names_file_column_and_row(tmp_path):
    time, q, dq, tau = _arrays()
    tau[31, 2] = np.nan
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    with pytest.raises(ShapeError) as err:
        load_log(_csv_mapping(tmp_path))
    text = str(err.value)
    assert str(tmp_path / "log.csv") in text and "'tau3'" in text and "row 31" in text
    assert "\n" not in text


def test_junk_cell_named(tmp_path):
    time, q, dq, tau = _arrays()
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    lines = (tmp_path / "log.csv").read_text().splitlines()
    cells = lines[8].split(",")
    cells[2] = "oops"
    lines[8] = ",".join(cells)
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ShapeError, match=r"log\.csv: column 'q2' holds 'oops' at row 7"):
        load_log(_csv_mapping(tmp_path))


def test_lengths_that_differ(tmp_path):
    time, q, _, tau = _arrays(n=2)
    np.savez(tmp_path / "log.npz", t=time, q=q[:-3], tau=tau)
    with pytest.raises(ShapeError, match=r"log\.npz: q .* 47 rows but the time column .* 50"):
        load_log(
            {
                "log": {"file": "log.npz", "format": "npz", "joint_names": ["a", "b"]},
                "time": {"array": "t", "base": "stamps"},
                "q": {"array": "q"},
                "tau": {"array": "tau"},
            },
            base_dir=tmp_path,
        )


def test_a_log_too_large_is_refused_with_the_figure(tmp_path):
    time, q, dq, tau = _arrays(n_rows=2000)
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    with pytest.raises(ConfigError, match=r"log\.csv: loading about \d+ rows × 10 columns needs"):
        load_log(_csv_mapping(tmp_path), max_bytes=100_000)
    assert load_log(_csv_mapping(tmp_path), max_bytes=10_000_000).n_samples == 2000


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ("[log]\nbogus = 1\n", "unknown key 'bogus'"),
        ("[extra]\n", "unknown section 'extra'"),
        ("[time]\nbase = 'ticks'\n", "rate"),
        ("[tau]\nunit = 'A'\n", "gains"),
        ("[q]\ncolumns = ['q1', 2]\n", "not mixed"),
        ("[q]\ncolumns = ['nope', 'q2', 'q3']\n", "'nope', which is not a column"),
        ("[q]\nunit = 'grad'\n", "unit = 'grad' is not one of rad, deg"),
    ],
)
def test_mapping_errors_name_the_file_and_key(tmp_path, edit, match):
    time, q, dq, tau = _arrays()
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    import tomllib

    mapping = tomllib.loads(_csv_mapping(tmp_path).read_text())
    for section, table in tomllib.loads(edit).items():
        mapping.setdefault(section, {}).update(table)
    from fuzz_support import dumps

    file = _write_toml(tmp_path / "bad.toml", dumps(mapping))
    with pytest.raises(NdobError, match=match) as err:
        load_log(file)
    assert "bad.toml" in str(err.value) or "log.csv" in str(err.value)


def test_read_mapping_records_the_model(tmp_path):
    file = _write_toml(
        tmp_path / "m.toml",
        '[log]\nfile = "x.csv"\nurdf = "arm.urdf"\n[time]\ncolumn = 0\nbase = "stamps"\n[q]\ncolumns = [1]\n'
        "[tau]\ncolumns = [2]\n",
    )
    spec = read_mapping(file)
    assert spec.model == str((tmp_path / "arm.urdf").resolve())


# --------------------------------------------------------------------------- the UR10 logs


def test_ur10_current_times_drive_gains():
    """τ = K I with the gains of the data README, on the raw columns read with numpy."""
    for name, width in (("link4", 25), ("no_torque", 31)):
        raw = np.loadtxt(bundled_ur10(name), delimiter=",")
        assert raw.shape[1] == width
        log = load_ur10_ext_observer(bundled_ur10(name), time_base="stamps")
        np.testing.assert_array_equal(log.time, raw[:, 0])
        np.testing.assert_array_equal(log.q, raw[:, 1:7])
        np.testing.assert_array_equal(log.dq, raw[:, 7:13])
        np.testing.assert_array_equal(log.tau, raw[:, 13:19] * np.array(UR10_GAINS))
        if width == 31:
            np.testing.assert_array_equal(log.tau_commanded, raw[:, 25:31])
        else:
            assert log.tau_commanded is None
        assert log.units["tau"] == "A" and log.model == "ur10"
    assert UR10_GAINS == (10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232)


@pytest.mark.skipif(
    not (DATA / "ur10_ext_observer").is_dir(), reason=f"no {DATA}/ur10_ext_observer"
)
def test_bundled_ur10_copies_are_the_shared_files():
    for name in ("link4", "ur-static", "no_torque"):
        shared = DATA / "ur10_ext_observer" / f"{name}.csv"
        assert bundled_ur10(name).read_bytes() == shared.read_bytes()
    notice = (bundled_ur10("link4").parent / "NOTICE").read_text()
    assert "Copyright (c) 2020 Stanislav Mikhel" in notice and "MIT License" in notice


# --------------------------------------------------------------------------- the Panda log


def _raw_panda():
    t = np.loadtxt(PANDA / "exciting_traj_time.txt")
    arrays = {
        k: np.loadtxt(PANDA / f"exciting_traj_{f}.txt")
        for k, f in (("q", "positions"), ("dq", "velocity"), ("tau", "torques"))
    }
    return t, arrays


def _integral_mismatch(time, q, dq):
    """max over t of |q(t) − q(0) − ∫₀ᵗ q̇ dt| per joint (trapezoidal rule)."""
    steps = 0.5 * (dq[1:] + dq[:-1]) * np.diff(time)[:, None]
    integral = q[0] + np.concatenate([np.zeros((1, q.shape[1])), np.cumsum(steps, axis=0)])
    return np.abs(integral - q).max(axis=0)


@needs_panda
def test_panda_layout_by_a_physical_property():
    """q measured is the integral of q̇ measured: within 0.02 rad over 21 s and 1.5–3 rad of
    motion per joint for the row-major reading (joint after joint within a sample); the
    column-major reading of the same files misses by radians."""
    for time_base in ("stamps", "ticks"):
        log = load_panda_excitation(time_base=time_base)
        assert np.all(_integral_mismatch(log.time, log.q, log.dq) < 0.02), time_base
        assert np.all(np.ptp(log.q, axis=0) > 1.4)
    t, raw = _raw_panda()
    wrong = _integral_mismatch(t, raw["q"].reshape(7, -1).T, raw["dq"].reshape(7, -1).T)
    assert np.all(wrong > 1.0)


@needs_panda
def test_panda_repeats_and_skipped_ticks_counted_independently():
    t, raw = _raw_panda()
    q, dq = raw["q"].reshape(-1, 7), raw["dq"].reshape(-1, 7)
    repeat = np.r_[False, np.all(q[1:] == q[:-1], axis=1) & np.all(dq[1:] == dq[:-1], axis=1)]
    kept = t[~repeat]
    # the tick nearest each stamp, in the phase that fits the stamps best, one tick at least
    r = (kept - kept[0]) / 1e-3
    phase = np.arctan2(np.sin(2 * np.pi * r).mean(), np.cos(2 * np.pi * r).mean()) / (2 * np.pi)
    ticks = [0]
    for value in r[1:]:
        ticks.append(max(round(value - phase), ticks[-1] + 1))
    ticks = np.diff(ticks)
    log = load_panda_excitation(time_base="ticks")
    m = log.metadata
    assert m["repeats_merged"] == int(repeat.sum())
    assert m["ticks_skipped"] == int((ticks - 1).sum())
    assert m["skip_events"] == int((ticks > 1).sum())
    assert log.n_samples == t.size - int(repeat.sum())
    # the README's orders of magnitude: about 1 250 repeats and 1 560 skips
    assert 1150 <= m["repeats_merged"] <= 1350
    assert 1400 <= m["skip_events"] <= 1700
    np.testing.assert_array_equal(np.diff(log.time / 1e-3).round(), ticks)
    assert abs(log.duration - (kept[-1] - kept[0])) < 2e-3  # the rebuilt clock does not drift
    assert log.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert log.model == "panda" and log.metadata["licence"].startswith("GPL-3.0")


def test_a_missing_data_folder_says_where_to_point(tmp_path):
    with pytest.raises(ConfigError, match="NDOB_DATA_DIR"):
        load_panda_excitation(tmp_path / "absent", time_base="ticks")


def test_data_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("NDOB_DATA_DIR", str(tmp_path))
    assert data_dir() == tmp_path
    monkeypatch.delenv("NDOB_DATA_DIR")
    assert data_dir() == Path(__file__).resolve().parents[1].parent / "shared" / "data"
    assert os.environ.get("NDOB_DATA_DIR") is None


def test_the_bundled_mapping_reads_link4_like_the_loader():
    mapping = bundled_ur10("link4").with_suffix(".toml")
    by_mapping = load_log(mapping)
    by_loader = load_ur10_ext_observer(bundled_ur10("link4"), time_base="stamps")
    for name in ("time", "q", "dq", "tau"):
        np.testing.assert_array_equal(getattr(by_mapping, name), getattr(by_loader, name))
    assert by_mapping.joint_names == by_loader.joint_names and by_mapping.model == "ur10"


def test_log_info_prints_the_counts(tmp_path, capsys):
    from ndob.cli import main

    kept_ticks, stamps, q, counts, _ = _ticked_log()
    np.savez(tmp_path / "log.npz", t=stamps, q=q)
    _write_toml(
        tmp_path / "m.toml",
        '[log]\nfile = "log.npz"\nformat = "npz"\njoint_names = ["a", "b"]\n'
        '[time]\narray = "t"\nbase = "ticks"\nrate = 1000.0\nrepeat_signals = ["q"]\n'
        '[q]\narray = "q"\n[tau]\narray = "q"\n',
    )
    assert main(["log-info", str(tmp_path / "m.toml")]) == 0
    out = capsys.readouterr().out
    assert f"samples    {kept_ticks.size}" in out
    assert f"{counts['repeats_merged']} repeated readings merged" in out
    assert f"{counts['ticks_skipped']} ticks skipped in {counts['skip_events']} gaps" in out
    assert main(["log-info", str(tmp_path / "absent.toml")]) == 2
    assert capsys.readouterr().err.startswith("ndob: error: log mapping")


def test_a_row_with_an_extra_cell_is_refused(tmp_path):
    """pandas accepts it silently when reading only the mapped columns (found by the fuzz
    family); the loader parses every column so that it is refused with its line."""
    time, q, dq, tau = _arrays()
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    lines = (tmp_path / "log.csv").read_text().splitlines()
    lines[12] += ",0.5"
    (tmp_path / "log.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ShapeError, match=r"log\.csv: not a regular CSV table.*line 13"):
        load_log(_csv_mapping(tmp_path))


def test_quoted_header_names_and_a_byte_order_mark(tmp_path):
    time, q, dq, tau = _arrays(n_rows=10)
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    text = (tmp_path / "log.csv").read_text().splitlines()
    text[0] = ",".join(f'"{h}"' for h in text[0].split(","))
    (tmp_path / "log.csv").write_bytes(b"\xef\xbb\xbf" + ("\n".join(text) + "\n").encode())
    log = load_log(_csv_mapping(tmp_path))
    np.testing.assert_array_equal(log.time, time)
    np.testing.assert_array_equal(log.tau, tau)


def test_the_mapping_example_of_docs_data_md_loads(tmp_path):
    """The complete example of docs/data.md, as written, on a CSV laid out as it says."""
    doc = (Path(__file__).resolve().parents[1] / "docs" / "data.md").read_text()
    example = doc.split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "run_42.toml").write_text(example)
    rng = np.random.default_rng(4)
    n_rows = 30
    stamps_ms = np.arange(n_rows) * 1.0 + rng.uniform(-0.2, 0.2, n_rows)
    q, dq, current, tau_d = (rng.uniform(-1, 1, (n_rows, 7)) for _ in range(4))
    frame = {"stamp": stamps_ms}
    frame |= {f"q{k + 1}": q[:, k] for k in range(7)}
    frame |= {f"dq{k + 1}": dq[:, k] for k in range(7)}  # columns 8..14
    frame |= {f"i{k + 1}": current[:, k] for k in range(7)}
    frame |= {f"tau_d{k + 1}": tau_d[:, k] for k in range(7)}
    pd.DataFrame(frame).to_csv(tmp_path / "run_42.csv", index=False)
    log = load_log(tmp_path / "run_42.toml")
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.dq, dq)
    np.testing.assert_array_equal(log.tau, current * [10.0, 10.7, 8.5, 9.0, 9.5, 10.1, 10.1])
    np.testing.assert_array_equal(log.tau_commanded, tau_d)
    assert log.time_base == "ticks" and log.model == "panda"
    np.testing.assert_allclose(log.time - log.time[0], np.arange(n_rows) * 1e-3, atol=1e-15)


def test_arrays_of_another_width_than_the_joints(tmp_path):
    time, q, _, tau = _arrays(n=3)
    np.savez(tmp_path / "log.npz", t=time, q=q, tau=tau[:, :2])
    with pytest.raises(
        ShapeError, match=r"log\.npz: tau \(tau\[:, 0\], tau\[:, 1\]\) has 2 columns for 3 joints"
    ):
        load_log(
            {
                "log": {"file": "log.npz", "format": "npz", "joint_names": ["a", "b", "c"]},
                "time": {"array": "t", "base": "stamps"},
                "q": {"array": "q"},
                "tau": {"array": "tau"},
            },
            base_dir=tmp_path,
        )


def test_rows_are_counted_across_csv_chunks(tmp_path, monkeypatch):
    """A CSV is parsed in chunks: a bad cell's row and a bad line's number are the file's."""
    import ndob.logs.tables as tables

    monkeypatch.setattr(tables, "CHUNK_ROWS", 4)
    time, q, dq, tau = _arrays(n_rows=30)
    _write_csv(tmp_path / "log.csv", time, q, dq, tau)
    log = load_log(_csv_mapping(tmp_path))
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.time, time)
    lines = (tmp_path / "log.csv").read_text().splitlines()
    cells = lines[22].split(",")
    cells[5] = "junk"  # dq2 of data row 21
    bad = lines.copy()
    bad[22] = ",".join(cells)
    (tmp_path / "log.csv").write_text("\n".join(bad) + "\n")
    with pytest.raises(ShapeError, match=r"column 'dq2' holds 'junk' at row 21"):
        load_log(_csv_mapping(tmp_path))
    bad = lines.copy()
    bad[18] += ",1.0"
    (tmp_path / "log.csv").write_text("\n".join(bad) + "\n")
    with pytest.raises(ShapeError, match=r"line 19"):
        load_log(_csv_mapping(tmp_path))
