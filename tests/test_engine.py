"""The composed loop: compiled and interpreted give the same numbers, batches the same
metrics, divergence the same message; structures, caching and the "why not compiled"."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from loop_cases import (
    CASES,
    assert_close_metrics,
    assert_same,
    case,
    diverging,
    with_settings,
)
from ndob import simulate, simulate_batch
from ndob.analysis.metrics import compute_metrics
from ndob.engine import compose
from ndob.engine.spec import pack_loop
from ndob.errors import ConfigError, SimulationDiverged
from ndob.observers import NonlinearObserver
from ndob.reference_kernels import floor_mod


@pytest.fixture(scope="module")
def runs():  # type: ignore[no-untyped-def]
    """Each case run on both paths, once for the module."""
    out = {}
    for name in CASES:
        parts = case(name)
        out[name] = (
            simulate(*parts, path="python"),
            simulate(*parts, path="compiled"),
        )
    return out


@pytest.mark.parametrize("name", CASES)
def test_compiled_equals_interpreted(runs, name: str) -> None:  # type: ignore[no-untyped-def]
    python, compiled = runs[name]
    assert_same(python, compiled)


def test_auto_takes_the_compiled_path_and_says_so() -> None:
    result = simulate(*case("planar2-acceleration-pdg"))
    assert result.metadata["path"] == "compiled"
    assert result.metadata["path_reason"] == "every component has a compiled form"


def test_saturation_and_noise_are_active(runs) -> None:  # type: ignore[no-untyped-def]
    _, saturated = runs["scara-momentum-saturated"]
    limit = np.array([30.0, 10.0, 80.0, 2.0])
    assert np.all(np.abs(saturated.tau) <= limit + 1e-12)
    assert np.any(np.isclose(np.abs(saturated.tau), limit))
    plant, ctrl, ref, settings = case("scara-acceleration-noise")
    quiet = simulate(plant, ctrl, ref, dataclasses.replace(settings, noise=type(settings.noise)()))
    assert not np.allclose(runs["scara-acceleration-noise"][1].q, quiet.q)


def test_divergence_is_the_same_on_both_paths() -> None:
    parts = diverging()
    caught = []
    for path in ("python", "compiled"):
        with pytest.raises(SimulationDiverged) as info:
            simulate(*parts, path=path)  # type: ignore[arg-type]
        caught.append(info.value)
    assert str(caught[0]) == str(caught[1]) and "at t =" in str(caught[0])
    assert caught[0].time == caught[1].time
    np.testing.assert_array_equal(caught[0].partial.q, caught[1].partial.q)


def test_batch_metrics_equal_those_of_single_runs(runs) -> None:  # type: ignore[no-untyped-def]
    for name in ("scara-paper-corrected", "scara-acceleration-noise", "planar3-paper-noise"):
        batch = simulate_batch([case(name)], threads=1).to_dicts()[0]
        assert_close_metrics(batch, compute_metrics(runs[name][1]).to_dict())
        assert batch["path"] == "compiled" and batch["error"] is None


def test_batch_of_parameter_samples_on_one_and_two_threads() -> None:
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    loops = []
    for weight in (5.0, 10.0, 20.0):
        from ndob.disturbances import DisturbanceSum, EndEffectorWrench

        friction = plant.disturbance.terms[0]
        disturbance = DisturbanceSum((friction, EndEffectorWrench.payload((weight,))))
        loops.append((dataclasses.replace(plant, disturbance=disturbance), ctrl, ref, settings))
    one = simulate_batch(loops, threads=1)
    two = simulate_batch(loops, threads=2)
    np.testing.assert_array_equal(one.rms_error, two.rms_error)
    for k, loop in enumerate(loops):
        single = compute_metrics(simulate(*loop)).to_dict()
        assert_close_metrics({m: getattr(one, m)[k] for m in single}, single)
    assert len({tuple(r) for r in one.rms_error}) == 3  # the weights change the numbers


def test_batch_reports_divergence_with_its_message() -> None:
    batch = simulate_batch([diverging(), with_settings(diverging(), state_bound=1e4)])
    assert batch.diverged.tolist() == [True, False]
    with pytest.raises(SimulationDiverged) as info:
        simulate(*diverging())
    assert batch.errors[0] is not None and batch.errors[0] in str(info.value)
    assert batch.recorded[0] < batch.recorded[1]


def test_batch_refuses_mixed_lengths_and_uncompilable_loops() -> None:
    with pytest.raises(ConfigError, match="must share both"):
        simulate_batch([case("planar2-acceleration-pdg"), case("scara-paper-corrected")])
    plant, ctrl, ref, settings = case("planar2-acceleration-pdg")
    model = ctrl.law.model
    observer = NonlinearObserver(
        model, lambda q, dq: 5.0 * np.eye(2), lambda q, dq: 5.0 * (model.mass_matrix(q) @ dq)
    )
    loop = (plant, dataclasses.replace(ctrl, observer=observer), ref, settings)
    with pytest.raises(ConfigError, match="batch sample 0 cannot be compiled: observer "):
        simulate_batch([loop])


def test_a_python_only_component_runs_interpreted_and_says_why() -> None:
    plant, ctrl, ref, settings = case("planar2-acceleration-pdg")
    model = ctrl.law.model
    observer = NonlinearObserver(
        model, lambda q, dq: 5.0 * np.eye(2), lambda q, dq: 5.0 * (model.mass_matrix(q) @ dq)
    )
    loop = (plant, dataclasses.replace(ctrl, observer=observer), ref, settings)
    result = simulate(*loop)
    assert result.metadata["path"] == "python"
    assert "NonlinearObserver calls arbitrary Python functions" in result.metadata["path_reason"]
    with pytest.raises(ConfigError, match="cannot run this loop: observer NonlinearObserver"):
        simulate(*loop, path="compiled")


def test_structure_ignores_numbers_but_not_kinds() -> None:
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    a = pack_loop(plant, ctrl, ref, settings)
    law = dataclasses.replace(ctrl.law, kp=2.0 * ctrl.law.kp)
    b = pack_loop(plant, dataclasses.replace(ctrl, law=law), ref, settings)
    assert a.structure.key() == b.structure.key()
    assert not np.array_equal(a.floats, b.floats)
    c = pack_loop(*case("scara-paper-printed"))  # another reference kind
    assert a.structure.key() != c.structure.key()


def test_floor_mod_is_numpy_mod_to_the_bit() -> None:
    rng = np.random.default_rng(4)
    periods = rng.uniform(0.1, 20.0, 300)
    times = np.concatenate(
        [rng.uniform(-50.0, 200.0, 300), periods * rng.integers(0, 5, 300), [0.0, -0.0]]
    )
    for t, p in zip(times, np.resize(periods, times.size), strict=True):
        got = floor_mod(float(t), float(p))
        want = float(np.mod(t, p))
        assert got == want and np.signbit(got) == np.signbit(want), (t, p)


_CACHE_REPORT = """
import json, sys
sys.path.insert(0, {tests!r})
from loop_cases import case
from ndob import simulate
from ndob.engine import compose
from ndob.simulation.run import compile_ahead
loops = [case(name) for name in {names!r}]
ahead = compile_ahead(loops) if {ahead!r} else 0
for loop in loops:
    simulate(*loop)
stats = {{m.__name__: [sum(m.run_loop.stats.cache_hits.values()),
                      sum(m.run_loop.stats.cache_misses.values())]
          for m in compose._LOADED.values()}}
print(json.dumps({{"ahead": ahead, "stats": stats}}))
"""


def _cache_report(tmp_path, names, ahead):  # type: ignore[no-untyped-def]
    env = {**os.environ, "NDOB_KERNEL_DIR": str(tmp_path)}
    script = _CACHE_REPORT.format(tests=os.path.dirname(__file__), names=names, ahead=ahead)
    out = subprocess.run([sys.executable, "-c", script], env=env, check=True, capture_output=True, text=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_composed_module_is_written_once_and_loaded_by_the_next_process(tmp_path) -> None:  # type: ignore[no-untyped-def]
    first = _cache_report(tmp_path, ["planar2-acceleration-pdg"], ahead=False)
    files = sorted(p.name for p in tmp_path.glob("ndob_loop_*.py"))
    stamps = [p.stat().st_mtime_ns for p in tmp_path.glob("ndob_loop_*.py")]
    second = _cache_report(tmp_path, ["planar2-acceleration-pdg"], ahead=False)
    assert len(files) == 1
    assert sorted(p.name for p in tmp_path.glob("ndob_loop_*.py")) == files
    assert [p.stat().st_mtime_ns for p in tmp_path.glob("ndob_loop_*.py")] == stamps
    assert list(first["stats"].values()) == [[0, 1]]  # compiled
    assert list(second["stats"].values()) == [[1, 0]]  # loaded from numba's cache


_KARNOPP_RUN = """
import json, sys
from numba import njit
for k in range({shift}):  # compile other functions first: numba's name counter moves on
    njit(lambda x, k=k: x + k)(1.0)
from ndob import simulate
from ndob.disturbances import KarnoppFriction
from ndob.models.planar import planar2r
from ndob.controllers import ComputedTorque, DisturbanceCompensated
from ndob.observers import MomentumObserver
from ndob.references import Sinusoid
from ndob.simulation import RigidBodyPlant, SimulationSettings
arm = planar2r()
plant = RigidBodyPlant(arm, KarnoppFriction((0.1,), (0.2,), (0.01,), (0.05,)), step=1e-3)
ctrl = DisturbanceCompensated(ComputedTorque.create(arm, 30.0, 8.0),
                              MomentumObserver.create(arm, [6.0, 9.0]))
result = simulate(plant, ctrl, Sinusoid.create([0.4, 0.3], [0.8, 1.2]),
                  SimulationSettings(duration=0.2))
print(json.dumps({{"path": result.metadata["path"], "q": result.q.tolist()}}))
"""


def test_a_loop_calling_a_large_kernel_runs_when_the_kernel_was_compiled_elsewhere(
    tmp_path,
) -> None:  # type: ignore[no-untyped-def]
    """The loop calls Karnopp's hold kernel by a name of ndob's (`jit.called`), so its
    cached code still finds the kernel after another process compiled the kernel again,
    under another numba-mangled name (the loop used to call address 0: a segfault)."""
    env = {
        **os.environ,
        "NDOB_KERNEL_DIR": str(tmp_path / "kernels"),
        "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
        "NDOB_QUIET": "1",
    }

    def run(shift: int) -> dict:  # type: ignore[type-arg]
        script = _KARNOPP_RUN.format(shift=shift)
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
        # a loop compiled for the first time has no list yet and no cache to forget
        assert "is missing" not in out.stderr, out.stderr[-2000:]
        return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]

    first = run(0)
    assert first["path"] == "compiled"
    assert list((tmp_path / "kernels").glob("ndob_loop_*.py.calls"))
    # the kernel's own cache gone: the next process compiles it anew, the loop it loads
    removed = [p for p in (tmp_path / "numba").rglob("*karnopp_hold*") if p.is_file()]
    assert removed
    for path in removed:
        path.unlink()
    second = run(7)
    assert second == first
    # the list of the kernels the loop calls gone: the loop compiles again, and says why
    calls = next((tmp_path / "kernels").glob("ndob_loop_*.py.calls"))
    calls.unlink()
    env.pop("NDOB_QUIET")
    script = _KARNOPP_RUN.format(shift=3)
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == first
    assert f"ndob: {calls} is missing: the list of the kernels this loop calls" in out.stderr
    assert calls.exists()  # written anew while the loop compiled


_BATCH_REPORT = """
import json, sys
sys.path.insert(0, {tests!r})
from loop_cases import case
from ndob import simulate_batch
names = {names!r}
batch = simulate_batch([case(name) for name in names], threads=1).to_dicts()
print(json.dumps({{"errors": [b["error"] for b in batch], "paths": [b["path"] for b in batch]}}))
"""


def test_a_batch_of_two_structures_compiles_their_batch_loops_side_by_side(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Two structures in one batch (a sweep over observer kinds): both `run_many` compile
    before the first runs, one here and one in a child process (`precompile`), and say so."""
    names = ["planar2-acceleration-pdg", "planar2-momentum-mismatch"]
    env = {**os.environ, "NDOB_KERNEL_DIR": str(tmp_path)}
    env.pop("NDOB_QUIET", None)
    script = _BATCH_REPORT.format(tests=os.path.dirname(__file__), names=names)
    out = subprocess.run([sys.executable, "-c", script], env=env, check=True, capture_output=True, text=True)  # fmt: skip
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report == {"errors": [None, None], "paths": ["compiled", "compiled"]}
    assert len(list(tmp_path.glob("ndob_loop_*.run_many.ok"))) == 2
    assert "ndob: compiling 2 loop structures for batches side by side" in out.stderr


def test_an_unwritable_kernel_folder_is_announced_not_silently_replaced(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """NDOB_KERNEL_DIR names a file: the loop is written to the private temporary folder
    instead, and stderr says so, naming both (it used to fall back in silence)."""
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    env = {**os.environ, "NDOB_KERNEL_DIR": str(blocker), "NDOB_QUIET": "1"}
    script = (
        f"import sys; sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
        "from loop_cases import case\nfrom ndob import simulate\n"
        "print(simulate(*case('planar2-acceleration-pdg')).metadata['path'])\n"
    )
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "compiled"
    assert f"cannot write compiled loops to {blocker}" in out.stderr
    assert "NDOB_KERNEL_DIR" in out.stderr


def test_compile_ahead_compiles_structures_side_by_side_for_the_cache(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Two structures: one compiled in this process, one in a child; every later process
    loads both from the cache and starts no child (the marks say they are compiled)."""
    names = ["planar2-acceleration-pdg", "planar2-momentum-mismatch"]
    first = _cache_report(tmp_path, names, ahead=True)
    assert first["ahead"] == 2
    assert len(list(tmp_path.glob("ndob_loop_*.run_loop.ok"))) == 2
    # one compiled here (a cache miss), the child's loaded from the cache (a hit)
    assert sorted(first["stats"].values()) == [[0, 1], [1, 0]]
    second = _cache_report(tmp_path, names, ahead=True)
    assert second["ahead"] == 0
    assert sorted(second["stats"].values()) == [[1, 0], [1, 0]]


def test_the_composed_source_only_calls_kernels() -> None:
    """The generated prelude composes: every line of a role function is a call, a loop over
    an output that it zeroes, or a copy; no formula of a component is restated."""
    spec = pack_loop(*case("scara-mismatch-pdg"))
    text = compose.prelude(spec.structure)
    body = [
        line.strip()
        for line in text.splitlines()
        if line.startswith("    ") and not line.strip().startswith(("for ", "return ("))
    ]
    for line in body:
        assert (
            line.startswith("k")
            or line in ("out[j] = 0.0", "pass", "SO[r, j] = SL[r, j]")
            or line.startswith("return (")
        ), line


def test_a_memo_packs_shared_components_once_and_changes_nothing() -> None:
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    other = dataclasses.replace(plant, step=plant.step / 2)
    memo: dict[object, object] = {}
    for p in (plant, other, plant):
        with_memo, without = (
            pack_loop(p, ctrl, ref, settings, memo=memo),
            pack_loop(p, ctrl, ref, settings),
        )
        assert np.array_equal(with_memo.floats, without.floats)
        assert np.array_equal(with_memo.ints, without.ints)
        assert with_memo.structure.key() == without.structure.key()
    packs = [key for key in memo if key[0] == "pack"]
    assert len(packs) == len({key[1:] for key in packs})  # one entry per object and arguments
