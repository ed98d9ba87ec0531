"""Sweeps: design parsing and its errors, sample reruns, kill-and-resume, Dask, divergence,
the CLI. Scenarios are the paper's SCARA cut to a fraction of a second."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ndob.cli import main
from ndob.errors import ConfigError
from ndob.scenario import bundled_scenario, load_scenario
from ndob.sweep import parse_design, rerun_sample, run_sweep, sample_values
from ndob.sweep.progress import Progress
from ndob.sweep.samples import sample_generator, sample_scenario

SRC = Path(__file__).resolve().parents[1] / "src"

MONTE_CARLO = """
[sweep]
samples = {samples}
seed = 7
cases = ["ctc", "dob"]
keep_timeseries = {keep}
chunk_size = {chunk}

[sweep.grid]

[sweep.parameters]
"plant.mass_scale" = {{ dist = "uniform", low = 0.8, high = 1.2, size = 4 }}
"disturbance.0.coulomb" = {{ dist = "uniform", low = 0.8, high = 1.2, scale = true }}
"disturbance.1.weights" = {{ dist = "uniform", low = 0.0, high = 2.0, scale = true }}
"cases.dob.alpha" = {{ dist = "loguniform", low = 5.0, high = 20.0 }}
"""


def write_scenario(
    folder: Path,
    sweep: str,
    duration: float = 0.3,
    path: str = "auto",
    plant_step: str = "1e-3",
    name: str = "scenario.toml",
) -> Path:
    """The paper's SCARA (printed-sign case dropped), short, with the given [sweep]."""
    text = bundled_scenario("paper_scara").read_text().split("[cases.dob_printed_sign]")[0]
    for key, value in (
        ("duration", str(duration)),
        ("plant_step", plant_step),
        ("path", f'"{path}"'),
        ("period", str(duration / 2)),
        ("switch_times", f"[{duration / 2}]"),
    ):
        text, count = re.subn(rf"^{key} = \S+", f"{key} = {value}", text, flags=re.M)
        assert count == 1, key
    file = folder / name
    file.write_text(text + sweep)
    return file


def monte_carlo(
    folder: Path, samples: int = 6, chunk: int = 2, keep: str = "[]", **kw: object
) -> Path:
    return write_scenario(folder, MONTE_CARLO.format(samples=samples, chunk=chunk, keep=keep), **kw)  # type: ignore[arg-type]


def same_row(rerun: dict, stored: pd.Series) -> bool:
    for key, value in rerun.items():
        other = stored[key]
        if value is None or (isinstance(value, float) and np.isnan(value)):
            if not pd.isna(other):
                return False
        elif value != other:
            return False
    return True


# --- design ---------------------------------------------------------------------------------


def test_design_parses_distributions_and_grid(tmp_path: Path) -> None:
    sweep = """
[sweep]
samples = 3
seed = 1
[sweep.parameters]
"plant.mass_scale" = { dist = "uniform", low = 0.8, high = 1.2, size = 4 }
"disturbance.0.viscous" = { dist = "normal", mean = 1.0, std = 0.1, scale = true }
"noise.seed" = { dist = "integers", low = 0, high = 1000 }
[sweep.grid]
"controller.kp" = [9.0, 16.0]
"cases.dob.gamma" = [2.0, 5.0, 10.0]
"""
    scenario = load_scenario(write_scenario(tmp_path, sweep))
    design = parse_design(scenario)
    assert design.n_points == 6 and design.n_samples == 18
    assert design.cases == ("ctc", "dob")
    assert design.parameter_columns() == [
        "controller.kp",
        "cases.dob.gamma",
        *[f"plant.mass_scale[{k}]" for k in range(4)],
        "disturbance.0.viscous:scale",
        "noise.seed",
    ]
    # Sample i takes grid point i mod P, row-major over the axes as written.
    assert [design.grid_point(i)["cases.dob.gamma"] for i in range(7)] == [2, 5, 10, 2, 5, 10, 2]
    assert design.grid_point(4)["controller.kp"] == 16.0
    values = sample_values(design, 4)
    sc = sample_scenario(scenario, design, 4)
    assert sc.law.keys["kp"] == 16.0 and sc.cases["dob"].observer.keys["gamma"] == 5.0
    assert sc.plant.mass_scale == [values[f"plant.mass_scale[{k}]"] for k in range(4)]
    nominal = np.array(scenario.disturbance[0].keys["viscous"])
    factor = values["disturbance.0.viscous:scale"]
    assert np.allclose(sc.disturbance[0].keys["viscous"], nominal * factor)
    assert isinstance(values["noise.seed"], int) and sc.noise.seed == values["noise.seed"]
    assert scenario.law.keys["kp"] == 16.0  # the base scenario is left alone


def test_sample_generator_is_the_spawned_child(tmp_path: Path) -> None:
    design = parse_design(load_scenario(monte_carlo(tmp_path, samples=9)))
    children = np.random.SeedSequence(design.seed).spawn(design.n_samples)
    for i in (0, 4, 8):
        expected = np.random.default_rng(children[i]).random(5)
        assert np.array_equal(sample_generator(design, i).random(5), expected)
    # More samples append: the first ones keep their values.
    larger = parse_design(load_scenario(monte_carlo(tmp_path, samples=9)), samples=50)
    assert sample_values(larger, 3) == sample_values(design, 3)


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (
            '"controller.kq" = { dist = "uniform", low = 1, high = 2 }',
            r"'controller\.kq'.*no key 'kq'",
        ),
        ('"controller.kp" = { dist = "normal", mean = 16, std = -1 }', "std must be non-negative"),
        ('"controller.kp" = { dist = "uniform", low = 2, high = 2 }', "low must be less than high"),
        ('"controller.kp" = { dist = "loguniform", low = 0, high = 2 }', "0 < low"),
        ('"controller.kp" = { dist = "gamma", low = 1, high = 2 }', "dist = 'gamma' is not one of"),
        ('"controller.kp" = { dist = "uniform", low = 1, hi = 2 }', "unknown key 'hi'"),
        (
            '"disturbance.5.coulomb" = { dist = "uniform", low = 1, high = 2 }',
            "2 \\[\\[disturbance\\]\\]",
        ),
        ('"cases.nope.alpha" = { dist = "uniform", low = 1, high = 2 }', "no case 'nope'"),
        ('"simulation.integrator" = { dist = "uniform", low = 1, high = 2 }', "not numeric"),
        ('"cases.dob.observer" = { dist = "uniform", low = 1, high = 2 }', "cannot be swept"),
        (
            '"disturbance.0.coulomb" = { dist = "uniform", low = 1, high = 2, size = 3, scale = true }',
            "3 factors do not fit",
        ),
        ('"plant.mass_scale" = { dist = "uniform", low = 1, high = 2, size = 0 }', "size must be"),
    ],
)
def test_design_errors_name_the_problem(tmp_path: Path, entry: str, message: str) -> None:
    sweep = f"[sweep]\nsamples = 4\n[sweep.parameters]\n{entry}\n"
    # An entry's own rules are checked on loading (so `ndob run` refuses them too), its
    # path and values against the scenario by `parse_design`.
    with pytest.raises(ConfigError, match=message):
        parse_design(load_scenario(write_scenario(tmp_path, sweep)))


@pytest.mark.parametrize(
    ("sweep", "message"),
    [
        (
            '[sweep]\nsamples = 0\n[sweep.parameters]\n"controller.kp" = { dist = "uniform", low = 1, high = 2 }\n',
            "samples = 0",
        ),
        ("[sweep]\nsamples = 0\n", "samples = 0"),
        (
            '[sweep]\nsamples = 2\n[sweep.grid]\n"controller.kp" = ["high"]\n',
            r"\[controller\]: 'kp' must be",
        ),
        ('[sweep]\nsamples = 2\n[sweep.grid]\n"controller.kp" = []\n', "non-empty list"),
        ("[sweep]\nsamples = 2\nkeep_timeseries = [-1]\n", "keep_timeseries entry -1"),
        ('[sweep]\nsamples = 2\ncases = ["dob", "ghost"]\n', "no case 'ghost'"),
        ("[sweep]\nsamples = 2\nchunk_size = 0\n", "'chunk_size' must be ≥ 1"),
        ("[sweep]\nsamples = 2\nwhatever = 1\n", "unknown key 'whatever'"),
    ],
)
def test_sweep_section_errors(tmp_path: Path, sweep: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_design(load_scenario(write_scenario(tmp_path, sweep)))


def test_no_sweep_section_and_zero_samples_override(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"no \[sweep\] section"):
        parse_design(load_scenario(bundled_scenario("paper_scara")))
    with pytest.raises(ConfigError, match="samples = 0"):
        parse_design(load_scenario(monte_carlo(tmp_path)), samples=0)


def test_bundled_montecarlo_scenario() -> None:
    scenario = load_scenario(bundled_scenario("scara_montecarlo"))
    paper = load_scenario(bundled_scenario("paper_scara"))
    design = parse_design(scenario)
    assert design.n_samples == 200 and design.cases == ("ctc", "dob")
    assert set(scenario.cases) == {"ctc", "dob"}
    for section in ("simulation", "noise", "plant", "controller", "law", "reference"):
        assert getattr(scenario, section) == getattr(paper, section)
    assert scenario.disturbance == paper.disturbance
    # Every key is written out in the file, [sweep] included.
    text = bundled_scenario("scara_montecarlo").read_text()
    for key in ("samples", "seed", "cases", "keep_timeseries", "chunk_size"):
        assert re.search(rf"^{key} = ", text, flags=re.M), key
    assert "[sweep.parameters]" in text and "[sweep.grid]" in text
    weights = sample_scenario(scenario, design, 0).disturbance[1].keys["weights"]
    assert 0 <= weights[0] <= 20 and weights[1] == pytest.approx(weights[0] / 2)


# --- running --------------------------------------------------------------------------------


def test_rerun_sample_reproduces_its_row(tmp_path: Path) -> None:
    file = monte_carlo(tmp_path, samples=5, chunk=3)
    table = run_sweep(file, tmp_path / "out", workers=1, quiet=True)
    assert list(table["sample"]) == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]
    assert not table["diverged"].any() and table["error"].isna().all()
    assert set(table["path"]) == {"compiled"}  # the SCARA's composed loop
    for i in (0, 4):
        rows = rerun_sample(file, i)
        assert set(rows) == {"ctc", "dob"}
        for case, row in rows.items():
            stored = table[(table["sample"] == i) & (table["case"] == case)].iloc[0]
            assert list(row) == list(table.columns)
            assert same_row(row, stored), (i, case)
    stored = pd.read_parquet(tmp_path / "out" / "results.parquet")
    pd.testing.assert_frame_equal(stored, table)


def test_resume_skips_written_samples_and_rejects_another_design(tmp_path: Path) -> None:
    file = monte_carlo(tmp_path, samples=4, chunk=2, path="python", duration=0.1)
    out = tmp_path / "out"
    first = run_sweep(file, out, workers=1, quiet=True)
    parts = sorted((out / "table").glob("part-*.parquet"))
    stamps = {p: p.stat().st_mtime_ns for p in parts}
    again = run_sweep(file, out, workers=1, samples=6, quiet=True)
    assert {p: p.stat().st_mtime_ns for p in parts} == stamps
    assert len(again) == 12 and again["sample"].value_counts().eq(2).all()
    pd.testing.assert_frame_equal(again.iloc[:8], first)
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    assert [r["computed_samples"] for r in runs] == [4, 2]
    other = file.read_text().replace("high = 1.2, size = 4", "high = 1.3, size = 4")
    file.write_text(other)
    with pytest.raises(ConfigError, match="different design"):
        run_sweep(file, out, workers=1, quiet=True)


def test_kill_and_resume(tmp_path: Path) -> None:
    """SIGKILL a real sweep process mid-run; the rerun completes it without recomputing."""
    file = monte_carlo(tmp_path, samples=30, chunk=2, path="python", duration=0.2)
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "ndob.cli",
        "sweep",
        str(file),
        "--out",
        str(out),
        "--workers",
        "2",
    ]
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list((out / "table").glob("part-*.parquet")):
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        assert time.monotonic() < deadline, "no part file within 120 s"
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "results.parquet").exists()
    time.sleep(1.5)  # orphaned pool workers notice the dead parent and exit
    before = {
        p: (p.stat().st_mtime_ns, p.stat().st_ino) for p in (out / "table").glob("part-*.parquet")
    }
    done = sum(len(pd.read_parquet(p)) for p in before) // 2
    assert 0 < done < 30
    finished = subprocess.run(
        [*command, "--quiet"], env=env, capture_output=True, text=True, timeout=300
    )
    assert finished.returncode == 0, finished.stderr
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 60
    assert all(cases == ["ctc", "dob"] for cases in table.groupby("sample")["case"].apply(list))
    assert sorted(table["sample"].unique()) == list(range(30))
    for part, stamp in before.items():
        assert (part.stat().st_mtime_ns, part.stat().st_ino) == stamp
    runs = json.loads((out / "sweep.json").read_text())["runs"]
    assert (
        runs[-1]["reused_samples"] >= done
        and runs[-1]["computed_samples"] == 30 - runs[-1]["reused_samples"]
    )
    assert not list(out.rglob("*.tmp-*"))


def test_dask_local_cluster_gives_the_local_table(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    file = monte_carlo(tmp_path, samples=4, chunk=1)
    local = run_sweep(file, tmp_path / "local", workers=1, quiet=True)
    dask = run_sweep(file, tmp_path / "dask", executor="dask", dask_local=2, quiet=True)
    pd.testing.assert_frame_equal(local, dask)
    runs = json.loads((tmp_path / "dask" / "sweep.json").read_text())["runs"]
    assert runs[0]["executor"] == "dask"


def test_dask_scheduler_address(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    file = monte_carlo(tmp_path, samples=2, chunk=1)
    local = run_sweep(file, tmp_path / "local", workers=1, quiet=True)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        remote = run_sweep(
            file, tmp_path / "remote", executor="dask", scheduler=address, quiet=True
        )
    pd.testing.assert_frame_equal(local, remote)
    with pytest.raises(ConfigError, match="exactly one of"):
        run_sweep(file, tmp_path / "x", executor="dask", scheduler=address, dask_local=2)


def test_diverging_and_invalid_samples_are_rows(tmp_path: Path) -> None:
    sweep = """
[sweep]
samples = 2
seed = 3
cases = ["ctc", "dob"]
[sweep.grid]
"controller.kp" = [16.0, 1e8]
[sweep.parameters]
"cases.dob.alpha" = { dist = "uniform", low = 5.0, high = 15.0 }
"plant.mass_scale" = { dist = "uniform", low = -1.0, high = 2.0 }
"""
    table = run_sweep(
        write_scenario(tmp_path, sweep, duration=0.2), tmp_path / "out", workers=1, quiet=True
    )
    assert len(table) == 8
    kp = table["controller.kp"]
    good = table["plant.mass_scale"] > 0
    diverged = table[(kp == 1e8) & good]  # K_p T² = 100: computed torque alone diverges
    assert len(diverged) and diverged["diverged"].all()
    assert diverged["error"].str.contains("at t =").all()
    assert not table[(kp == 16.0) & good]["diverged"].any()
    invalid = table[~good]
    assert len(invalid) and not invalid["diverged"].any() and invalid["error"].notna().all()
    assert invalid["error"].str.contains("mass_scale").all()
    assert invalid["rms_error_q1"].isna().all()


def test_an_invalid_grid_value_is_refused_with_its_key(tmp_path: Path) -> None:
    sweep = """
[sweep]
samples = 1
[sweep.grid]
"plant.mass_scale" = [1.0, -1.0]
"""
    with pytest.raises(ConfigError, match="mass_scale"):
        run_sweep(write_scenario(tmp_path, sweep, duration=0.2), tmp_path / "out", workers=1)


def test_cli_sweep_writes_table_figures_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = """
[sweep]
samples = 1
cases = ["ctc", "dob"]
keep_timeseries = [0, 1, 2, 3, 4, 5]
chunk_size = 3
[sweep.grid]
"controller.kp" = [9.0, 16.0]
"cases.dob.gamma" = [2.0, 5.0, 10.0]
"""
    file = write_scenario(tmp_path, sweep, duration=0.2)
    out = tmp_path / "out"
    assert main(["sweep", str(file), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "dob beats ctc" in printed and "12 rows" in printed
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 12 and table["sample"].nunique() == 6
    names = {p.name for p in (out / "figures").glob("*.png")}
    assert {
        "error_bands.png",
        "hist_steady_state_error.png",
        "heatmap_steady_state_error.png",
    } <= names
    assert len(list((out / "timeseries").glob("sample-*/*.parquet"))) == 12
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["cases"]) == {"ctc", "dob"} and "dob<ctc" in summary["versus"]
    # Bad input is one line and status 2.
    assert (
        main(
            ["sweep", str(file), "--out", str(out), "--scheduler", "tcp://x:1", "--dask-local", "2"]
        )
        == 2
    )
    assert "either --scheduler or --dask-local" in capsys.readouterr().err


def test_progress_lines_and_quiet() -> None:
    stream = io.StringIO()
    progress = Progress(10, already=4, stream=stream)
    progress.update(6)
    progress.close()
    text = stream.getvalue()
    assert "resuming: 4 of 10" in text and "10/10 samples" in text and "\r" not in text
    silent = io.StringIO()
    quiet = Progress(10, quiet=True, stream=silent)
    quiet.update(10)
    quiet.close()
    assert silent.getvalue() == ""


def test_progress_bar_on_a_terminal() -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    progress = Progress(8, stream=stream)
    progress.update(2)
    progress.update(6)
    progress.close()
    text = stream.getvalue()
    assert text.count("\r[") == 2 and "8/8 samples" in text and "ETA" in text and "/s" in text
