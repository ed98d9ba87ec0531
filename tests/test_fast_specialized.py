"""Kernels generated per loop structure (`ndob.fast.specialize`) against the Python loop.

Each SCARA case of `fast_cases` (every observer, law, reference and disturbance, noise,
saturation and mismatch) runs in its generated kernel; it must match the Python loop to
`ATOL` and the generic kernel bit for bit (both follow the Python loop's operations).
Loops with another model take the generic kernel under `kernel="auto"`.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from fast_cases import CASES, assert_same, case, diverging, paper_friction
from ndob import fast
from ndob.disturbances import DisturbanceSum, EndEffectorWrench
from ndob.errors import ConfigError, SimulationDiverged
from ndob.fast import specialize
from ndob.results import SERIES
from ndob.simulation import simulate

SCARA_CASES = tuple(name for name in CASES if name.startswith("scara"))
METRICS = ("rms_error", "max_error", "steady_state_error", "disturbance_rms_error")


@pytest.mark.parametrize("name", SCARA_CASES)
def test_specialized_matches_python_and_generic_bits(name: str) -> None:
    parts = case(name)
    python = simulate(*parts)
    special = fast.simulate_compiled(*parts, kernel="specialized")
    generic = fast.simulate_compiled(*parts, kernel="generic")
    assert_same(python, special, expected_kernel="specialized")
    for series in SERIES:
        np.testing.assert_array_equal(getattr(special, series), getattr(generic, series))


def test_auto_picks_specialized_for_scara_and_generic_otherwise() -> None:
    scara = fast.simulate_compiled(*case("scara-paper-corrected"))
    planar = fast.simulate_compiled(*case("planar2-acceleration-pdg"))
    assert scara.metadata["kernel"] == "specialized"
    assert planar.metadata["kernel"] == "generic"
    with pytest.raises(ConfigError, match="SCARA"):
        fast.simulate_compiled(*case("planar2-acceleration-pdg"), kernel="specialized")
    with pytest.raises(ConfigError, match="kernel must be one of"):
        fast.simulate_compiled(*case("scara-paper-corrected"), kernel="fastest")
    with pytest.raises(ConfigError, match="kernel must be one of"):
        fast.run_batch([case("scara-paper-corrected")], kernel="fastest")


def test_divergence_in_specialized_kernel_matches_python() -> None:
    parts = diverging()
    with pytest.raises(SimulationDiverged) as py_exc:
        simulate(*parts)
    with pytest.raises(SimulationDiverged) as c_exc:
        fast.simulate_compiled(*parts, kernel="specialized")
    assert str(c_exc.value) == str(py_exc.value)
    assert_same(py_exc.value.partial, c_exc.value.partial, expected_kernel="specialized")


def test_batch_groups_structures_and_equals_generic() -> None:
    """A batch mixing structures (and a planar arm) gives the generic kernel's numbers."""
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    rng = np.random.default_rng(1)
    items = []
    for _ in range(4):
        payload = EndEffectorWrench.payload(tuple(rng.uniform(2.0, 12.0, 2)), (0.4,))
        disturbance = DisturbanceSum((paper_friction(4), payload))
        items.append((dataclasses.replace(plant, disturbance=disturbance), ctrl, ref, settings))
    items.insert(2, case("scara-momentum-saturated"))
    auto = fast.run_batch_arrays(items)
    generic = fast.run_batch_arrays(items, kernel="generic")
    assert auto.kernel == ("specialized",) * 5
    assert generic.kernel == ("generic",) * 5
    for name in METRICS:
        np.testing.assert_array_equal(getattr(auto, name), getattr(generic, name))
    stacked = fast.stack(items)
    assert len(stacked.structures) == 2
    mixed = fast.run_batch_arrays([case("planar2-acceleration-pdg")] * 2)
    assert mixed.kernel == ("generic", "generic")


def test_structure_key_ignores_numbers_but_not_kinds() -> None:
    a = fast.lower(*case("scara-paper-corrected"))
    plant, ctrl, ref, settings = case("scara-paper-corrected")
    heavier = EndEffectorWrench.payload((30.0, 1.0), (0.6,))
    other = dataclasses.replace(plant, disturbance=DisturbanceSum((paper_friction(4), heavier)))
    b = fast.lower(other, ctrl, ref, dataclasses.replace(settings, duration=0.7))
    c = fast.lower(*case("scara-paper-printed"))
    assert isinstance(a, fast.LoweredLoop) and isinstance(b, fast.LoweredLoop)
    assert isinstance(c, fast.LoweredLoop)
    assert specialize.structure_key(a.ints) == specialize.structure_key(b.ints)
    assert specialize.structure_key(a.ints) != specialize.structure_key(c.ints)


def test_generated_module_is_written_once_and_cached_for_the_next_process(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A second process loads the generated kernel's machine code from numba's disk cache."""
    script = textwrap.dedent(
        """
        import sys
        sys.path.insert(0, sys.argv[1])
        from fast_cases import case
        from ndob import fast
        from ndob.fast import specialize
        result = fast.simulate_compiled(*case("scara-paper-corrected"))
        module = specialize.kernels(fast.lower(*case("scara-paper-corrected")).ints)
        hits = sum(module.run_loop.stats.cache_hits.values())
        print(result.metadata["kernel"], hits, module.__file__)
        """
    )
    env = {**os.environ, "NDOB_KERNEL_DIR": str(tmp_path)}
    tests = os.path.dirname(__file__)
    runs = [
        subprocess.run(
            [sys.executable, "-c", script, tests],
            env=env,
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        ).stdout.split()
        for _ in range(2)
    ]
    (kernel1, hits1, file1), (kernel2, hits2, file2) = runs
    assert kernel1 == kernel2 == "specialized"
    assert file1 == file2 and file1.startswith(str(tmp_path))
    assert int(hits1) == 0 and int(hits2) >= 1
    assert len(list(tmp_path.glob("ndob_fast_spec_*.py"))) == 1


def test_floor_mod_is_numpy_mod_to_the_bit() -> None:
    """The square wave's phase without fmod below two periods equals numpy.mod exactly."""
    from numba import njit

    from ndob.fast.kernel_terms import floor_mod

    call = njit(lambda t, period: floor_mod(t, period))  # helpers have no Python wrapper
    rng = np.random.default_rng(5)
    periods = np.concatenate([rng.uniform(1e-3, 20.0, 300), [0.1, 0.3, 10.0, 2.0**-20]])
    for period in periods:
        ks = np.arange(0, 2000)
        times = np.concatenate([
            ks * 1e-3,  # control instants
            period * np.array([0.5, 1.0, 1.5, 2.0, 2.5, 3.0]),
            np.nextafter(period * np.array([1.0, 2.0]), 0.0),
            rng.uniform(-3.0 * period, 40.0 * period, 50),
        ])  # fmt: skip
        got = np.array([call(float(t), float(period)) for t in times])
        want = np.mod(times, period)
        np.testing.assert_array_equal(got, want)
        assert np.all(np.signbit(got) == np.signbit(want))


def test_unwritable_kernel_directory_falls_back_to_the_generic_kernel(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    def refuse(ints):  # type: ignore[no-untyped-def]
        raise PermissionError("read-only file system")

    monkeypatch.setattr(specialize, "kernels", refuse)
    parts = case("scara-paper-corrected")
    with pytest.warns(RuntimeWarning, match="generic kernel"):
        result = fast.simulate_compiled(*parts)
    assert result.metadata["kernel"] == "generic"
    with pytest.raises(ConfigError, match="could not be written"):
        fast.simulate_compiled(*parts, kernel="specialized")


def test_prune_deletes_only_old_files_of_other_versions(tmp_path) -> None:  # type: ignore[no-untyped-def]
    current = tmp_path / f"ndob_fast_spec_{specialize.source_version()}_aaaaaaaaaaaa.py"
    old_other = tmp_path / "ndob_fast_spec_0000000000_bbbbbbbbbbbb.py"
    new_other = tmp_path / "ndob_fast_spec_0000000000_cccccccccccc.py"
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old_cache = cache / f"{old_other.stem}.run_loop-10.py311.nbi"
    for path in (current, old_other, new_other, old_cache):
        path.write_text("# generated\n")
    now = 1e9
    long_ago = now - specialize.STALE_AFTER - 1.0
    for path in (current, old_other, old_cache):
        os.utime(path, (long_ago, long_ago))
    os.utime(new_other, (now - 60.0, now - 60.0))
    assert specialize.prune(tmp_path, now=now) == [old_other]
    assert current.exists() and new_other.exists()
    assert not old_other.exists() and not old_cache.exists()
