"""Every CLI command, good and bad input: one-line errors, exit status 2, outputs written."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ndob.cli import main
from ndob.scenario import bundled_scenario


def short_scenario(tmp_path, duration: float = 0.3, extra: str = "") -> str:
    text = bundled_scenario("paper_scara").read_text()
    text = text.replace("duration = 20.0", f"duration = {duration}")
    path = tmp_path / "short.toml"
    path.write_text(text + extra)
    return str(path)


def test_check_gains_text_and_json(capsys):
    assert (
        main(
            [
                "check-gains",
                "--kp",
                "16",
                "--kv",
                "6",
                "--alpha",
                "10",
                "--gamma",
                "10",
                "--joints",
                "4",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "[FAIL] K_v > gamma I" in out and "[ok] K_p symmetric positive definite" in out
    assert (
        main(
            [
                "check-gains",
                "--kp",
                "16,16",
                "--kv",
                "12",
                "--alpha",
                "10",
                "--gamma",
                "5",
                "--json",
            ]
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert report["all_hold"] is True


def test_check_gains_bad_input(capsys):
    with pytest.raises(SystemExit) as info:
        main(["check-gains", "--kp", "abc", "--kv", "6", "--alpha", "1", "--gamma", "1"])
    assert info.value.code == 2
    assert "expected a number" in capsys.readouterr().err
    assert (
        main(["check-gains", "--kp", "1,2", "--kv", "1,2,3", "--alpha", "1", "--gamma", "1"]) == 2
    )
    err = capsys.readouterr().err
    assert err.startswith("ndob: error:") and err.count("\n") == 1


def test_run_writes_every_output(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", short_scenario(tmp_path), "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["cases"]) == {"ctc", "dob", "dob_printed_sign"}
    for case in metrics["cases"].values():
        assert len(case["rms_error"]) == 4 and isinstance(case["diverged"], bool)
    assert "disturbance_rms_error" in metrics["cases"]["dob"]
    assert "disturbance_rms_error" not in metrics["cases"]["ctc"]
    for stem in ("fig2_joint_positions", "fig3_disturbances"):
        assert (out / f"{stem}.png").stat().st_size > 1000 and (out / f"{stem}.svg").exists()
    assert (out / "timeseries" / "dob.csv").exists() and (out / "timeseries" / "dob.json").exists()
    report = (out / "report.md").read_text()
    assert "Theorem 1" in report and "erratum" in report
    assert "running case" in capsys.readouterr().err  # progress


def test_run_bad_inputs(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["run", short_scenario(tmp_path, extra="\n[bogus]\nx = 1\n")]) == 2
    err = capsys.readouterr().err
    assert "unknown section 'bogus'" in err and "short.toml" in err and err.count("\n") == 1


def test_models_lists_bundled_robots(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for name in ("scara", "puma560", "stanford", "panda", "ur5", "planar2r", "planar_nr"):
        assert name in out


def test_help_of_every_command():
    for cmd in ([], ["reproduce"], ["run"], ["check-gains"], ["models"], ["sweep"]):
        proc = subprocess.run(
            [sys.executable, "-m", "ndob.cli", *cmd, "--help"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert proc.returncode == 0 and "usage: ndob" in proc.stdout


def test_no_traceback_from_subprocess(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ndob.cli", "run", str(tmp_path / "missing.toml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_kinds_lists_every_registered_kind_with_its_keys(capsys):
    from ndob.registry import default

    assert main(["kinds"]) == 0
    out = capsys.readouterr().out
    for kind in default().kinds:
        assert f"{kind.name} " in out and kind.cls.__qualname__ in out
        for key in kind.fields:
            assert f" {key} " in out
    assert main(["kinds", "--role", "observer"]) == 0
    observers = capsys.readouterr().out
    assert "momentum" in observers and "stribeck" not in observers


def test_kinds_into_a_closed_pipe_is_not_an_error():
    proc = subprocess.run(
        f"{sys.executable} -m ndob.cli kinds | head -1",
        shell=True,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.stdout.strip() and "error" not in proc.stderr


def test_building_the_parser_loads_no_command_library():
    """`ndob --help`, and every command before it runs, builds the whole parser: that must
    import no numerics (the tune command's arguments once pulled in ndob.tune, matplotlib
    and numba, about 0.9 s, for every command)."""
    code = (
        "import sys, ndob.cli; ndob.cli.build_parser(); "
        "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('ndob', 'numpy', 'matplotlib', 'numba', 'pinocchio', 'scipy'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert set(out.stdout.split()) == {"ndob", "ndob.cli", "ndob.errors"}, out.stdout
