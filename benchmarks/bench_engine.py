"""The compiled engine against the commit before it, both timed in this run.

    python benchmarks/bench_engine.py [--baseline REV] [--quick] [--only NAME ...]

The baseline is checked out with `git worktree` into a temporary folder and run from its own
sources (`PYTHONPATH=<worktree>/src`) with the same interpreter and packages; each side runs
in child processes with its own kernel and numba cache folders, so neither reuses the
other's compiled code. Every row prints both figures and their ratio (new / baseline; below 1
is faster). Rows:

- `scara 0.25 ms`, `scara 1 ms`: one 10 s run of the paper's SCARA loop (computed torque,
  the paper observer, Stribeck friction, the 10 N → 5 N payload), warm; the
  baseline is its specialised kernel (`fast.simulate_compiled`); the whole call is timed
  (packing, the compiled loop, assembling the result), best of 10 in each of
  `--processes` processes per side;
- `panda 0.5 ms`: wall seconds per simulated second of the Panda loop (computed torque,
  the paper observer, friction, a payload; 10 s new, `--panda-seconds` on the baseline,
  which runs it in Python);
- `scara batch`: 10 000 paper-scenario samples (random friction scale and payload weights)
  of 10 s at 1 ms plant step, building the loops included, `NUMBA_NUM_THREADS=2`;
- `panda batch`: 1000 Panda samples of 10 s on 2 threads; the baseline had no compiled
  Panda, so its figure is its single-run cost × samples / 2 (extrapolated, marked so);
- `cold compile`: `ndob reproduce` in empty cache folders minus the same command warm;
- `warm reproduce`: `ndob reproduce` with every cache filled, best of 3.

`--quick` shrinks the batches (1000 SCARA, 50 Panda samples) for a first look.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from benchkit import best as best_of
from benchkit import side_env, worktree

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: The last commit before the compiled engine (issue 9): specialised SCARA kernels, a generic
#: kernel for planar arms, every other robot on the Python loop.
BASELINE = "1da70f6"
THREADS = "2"
PANDA_POSE = (0.0, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8)


# --------------------------------------------------------------------------- child side
# Everything below `_child_*` runs inside one side's process and uses only the public classes
# both commits share; the calls that differ are chosen by `side`.


def _paper_loop(plant_step: float) -> tuple[Any, Any, Any]:
    from ndob.controllers import ComputedTorque, DisturbanceCompensated
    from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
    from ndob.models import Scara
    from ndob.observers import PaperObserver
    from ndob.references import SquareWave
    from ndob.simulation import RigidBodyPlant

    disturbance = DisturbanceSum(
        (StribeckFriction(), EndEffectorWrench.payload((10.0, 5.0), (7.0,)))
    )
    plant = RigidBodyPlant(Scara(), disturbance, step=plant_step)
    law = ComputedTorque.create(Scara(), 16.0, 6.0)
    controller = DisturbanceCompensated(law, PaperObserver(Scara(), 10.0, 10.0))
    return plant, controller, SquareWave.create((0.5, 0.5, 0.1, 0.5), 10.0)


def _panda_loop(plant_step: float, weight: float = 10.0, scale: float = 1.0) -> tuple[Any, ...]:
    import numpy as np

    from ndob.controllers import ComputedTorque, DisturbanceCompensated
    from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
    from ndob.models import load
    from ndob.observers import PaperObserver
    from ndob.references import Sinusoid
    from ndob.simulation import RigidBodyPlant

    model = load("panda")
    n = model.n_joints
    friction = StribeckFriction(
        (0.3 * scale,) * n, (0.5 * scale,) * n, (0.1 * scale,) * n, (0.05,) * n
    )
    payload = EndEffectorWrench.payload((0.0, weight), (0.5,))
    plant = RigidBodyPlant(model, DisturbanceSum((friction, payload)), step=plant_step)
    law = ComputedTorque.create(model, 100.0, 20.0)
    controller = DisturbanceCompensated(law, PaperObserver(model, 5.0, 5.0))
    reference = Sinusoid.create(np.full(n, 0.2), np.full(n, 0.3), 0.0, np.array(PANDA_POSE))
    return plant, controller, reference


def _scara_samples(count: int, seed: int = 0) -> list[tuple[Any, ...]]:
    """Paper loops with the friction scaled by U(0.5, 1.5) and payload weights U(5, 15) N
    then U(2.5, 7.5) N, 10 s at 1 ms plant step (the baseline benchmark's own batch)."""
    import dataclasses

    import numpy as np

    from ndob.disturbances import DisturbanceSum, EndEffectorWrench, StribeckFriction
    from ndob.simulation import SimulationSettings

    rng = np.random.default_rng(seed)
    plant, controller, reference = _paper_loop(1e-3)
    friction, settings = StribeckFriction(), SimulationSettings(duration=10.0)
    items = []
    for _ in range(count):
        scale = rng.uniform(0.5, 1.5)
        scaled = dataclasses.replace(
            friction,
            coulomb=tuple(scale * np.array(friction.coulomb)),
            static=tuple(scale * np.array(friction.static)),
            viscous=tuple(scale * np.array(friction.viscous)),
        )
        payload = EndEffectorWrench.payload((rng.uniform(5, 15), rng.uniform(2.5, 7.5)), (7.0,))
        sample = dataclasses.replace(plant, disturbance=DisturbanceSum((scaled, payload)))
        items.append((sample, controller, reference, settings))
    return items


def _run_one(side: str, plant: Any, controller: Any, reference: Any, settings: Any) -> Any:
    if side == "new":
        import ndob

        return ndob.simulate(plant, controller, reference, settings)
    from ndob import fast
    from ndob.simulation import simulate

    if fast.supports(plant, controller, reference, settings)[0]:
        return fast.simulate_compiled(plant, controller, reference, settings)
    return simulate(plant, controller, reference, settings)


def _child_scara(side: str, plant_step: float) -> dict[str, float]:
    from ndob.simulation import SimulationSettings

    plant, controller, reference = _paper_loop(plant_step)
    settings = SimulationSettings(duration=10.0)
    result = _run_one(side, plant, controller, reference, settings)  # compile or load
    path = str(result.metadata.get("path"))
    seconds = best_of(lambda: _run_one(side, plant, controller, reference, settings), 10)
    return {"seconds": seconds, "path": path}  # type: ignore[dict-item]


def _child_panda(side: str, seconds: float) -> dict[str, float]:
    from ndob.simulation import SimulationSettings

    plant, controller, reference = _panda_loop(5e-4)
    _run_one(side, plant, controller, reference, SimulationSettings(duration=0.05))
    settings = SimulationSettings(duration=seconds)
    result = _run_one(side, plant, controller, reference, settings)
    wall = best_of(lambda: _run_one(side, plant, controller, reference, settings), 2)
    return {"per_second": wall / seconds, "path": str(result.metadata.get("path"))}  # type: ignore[dict-item]


def _child_scara_batch(side: str, count: int) -> dict[str, float]:
    start = time.perf_counter()
    if side == "new":
        import ndob

        ndob.simulate_batch(_scara_samples(2))  # load the compiled loop
        start = time.perf_counter()
        out = ndob.simulate_batch(_scara_samples(count))
        diverged = int(out.diverged.sum())
    else:
        from ndob import fast

        fast.run_batch_arrays(fast.stack(_scara_samples(2)))
        start = time.perf_counter()
        metrics = fast.run_batch_arrays(fast.stack(_scara_samples(count)))
        diverged = int(metrics.diverged.sum())
    return {"seconds": time.perf_counter() - start, "diverged": diverged}


def _child_panda_batch(count: int) -> dict[str, float]:
    import numpy as np

    import ndob
    from ndob.simulation import SimulationSettings

    rng = np.random.default_rng(1)
    settings = SimulationSettings(duration=10.0)

    def items(k: int) -> list[tuple[Any, ...]]:
        return [
            (*_panda_loop(5e-4, rng.uniform(5.0, 15.0), rng.uniform(0.5, 1.5)), settings)
            for _ in range(k)
        ]

    ndob.simulate_batch(items(2))
    start = time.perf_counter()
    out = ndob.simulate_batch(items(count))
    return {"seconds": time.perf_counter() - start, "diverged": int(out.diverged.sum())}


def child(task: str, side: str, arg: float) -> None:
    if task == "scara":
        out = _child_scara(side, arg)
    elif task == "panda":
        out = _child_panda(side, arg)
    elif task == "scara_batch":
        out = _child_scara_batch(side, int(arg))
    elif task == "panda_batch":
        out = _child_panda_batch(int(arg))
    else:
        raise SystemExit(f"unknown task {task!r}")
    print("RESULT " + json.dumps(out), flush=True)


# --------------------------------------------------------------------------- parent side


class Side:
    """One commit's sources and its private cache folders."""

    def __init__(self, name: str, src: Path, scratch: Path) -> None:
        self.name, self.src = name, src
        self.kernels, self.numba = scratch / f"{name}-kernels", scratch / f"{name}-numba"

    def env(self) -> dict[str, str]:
        return side_env(self.src, self.kernels, self.numba, THREADS)

    def clear(self) -> None:
        for folder in (self.kernels, self.numba):
            shutil.rmtree(folder, ignore_errors=True)

    def task(self, task: str, arg: float) -> dict[str, Any]:
        proc = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--child", task, self.name, str(arg)],
            env=self.env(),
            capture_output=True,
            text=True,
            check=False,
        )
        for line in proc.stdout.splitlines():
            if line.startswith("RESULT "):
                result: dict[str, Any] = json.loads(line[len("RESULT ") :])
                return result
        raise RuntimeError(f"{self.name} {task} failed:\n{proc.stdout}\n{proc.stderr}")

    def reproduce(self, out: Path) -> float:
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "ndob.cli", "reproduce", "--out", str(out)],
            env=self.env(),
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"{self.name} reproduce failed:\n{proc.stderr}")
        return time.perf_counter() - start


def _row(label: str, new: float, old: float | None, unit: str, note: str = "") -> None:
    ratio = f"{new / old:8.2f}" if old else f"{'':>8}"
    shown_old = f"{old:12.4g}" if old is not None else f"{'-':>12}"
    print(f"{label:<20} {new:12.4g} {shown_old} {ratio}  {unit:<18} {note}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=BASELINE, help="git revision to compare against")
    parser.add_argument("--quick", action="store_true", help="smaller batches")
    parser.add_argument("--panda-seconds", type=float, default=2.0, help="baseline Panda run")
    parser.add_argument("--processes", type=int, default=5, help="processes per single-run row")
    parser.add_argument("--only", nargs="*", default=None, help="row groups to run")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        task, side, arg = args.child
        child(task, side, float(arg))
        return
    groups = set(args.only or ("scara", "panda", "batch", "compile"))
    scara_count, panda_count = (1000, 50) if args.quick else (10_000, 1000)

    with tempfile.TemporaryDirectory(prefix="ndob-bench-") as tmp:
        scratch = Path(tmp)
        new = Side("new", ROOT / "src", scratch)
        old_root = worktree(args.baseline, scratch / "baseline")
        old = Side("old", old_root / "src", scratch) if old_root else None
        try:
            print(f"baseline {args.baseline}, {THREADS} threads, python {sys.version.split()[0]}")
            print(f"{'':<20} {'new':>12} {'baseline':>12} {'ratio':>8}  {'unit':<18} note")
            if "compile" in groups:
                sides = [s for s in (new, old) if s]
                cold, warm = {}, {}
                for side in sides:
                    side.clear()
                    cold[side.name] = side.reproduce(scratch / f"{side.name}-cold")
                for side in sides:
                    warm[side.name] = min(
                        side.reproduce(scratch / f"{side.name}-warm") for _ in range(3)
                    )
                compile_new = cold["new"] - warm["new"]
                compile_old = cold["old"] - warm["old"] if old else None
                _row("cold compile", compile_new, compile_old, "s", "first run − warm run")
                _row("warm reproduce", warm["new"], warm.get("old"), "s", "best of 3")
            if "scara" in groups:
                for step, label in ((2.5e-4, "scara 0.25 ms"), (1e-3, "scara 1 ms")):
                    # Processes alternate between the sides; the best of all counts (a
                    # process's speed varies with where its arrays land and with load).
                    sides = [new, old] if old else [new]
                    runs: dict[str, list[dict[str, Any]]] = {side.name: [] for side in sides}
                    for _ in range(args.processes):
                        for side in sides:
                            runs[side.name].append(side.task("scara", step))
                    a = min(runs["new"], key=lambda r: float(r["seconds"]))
                    b = min(runs["old"], key=lambda r: float(r["seconds"])) if old else None
                    _row(
                        label,
                        1e3 * a["seconds"],
                        1e3 * b["seconds"] if b else None,
                        "ms per 10 s run",
                        f"{a['path']} vs {b['path']}" if b else a["path"],
                    )
            if "panda" in groups:
                a = new.task("panda", 10.0)
                b = old.task("panda", args.panda_seconds) if old else None
                _row(
                    "panda 0.5 ms",
                    a["per_second"],
                    b["per_second"] if b else None,
                    "s per simulated s",
                    f"{a['path']} vs {b['path']}" if b else a["path"],
                )
            if "batch" in groups:
                a = new.task("scara_batch", scara_count)
                b = old.task("scara_batch", scara_count) if old else None
                _row(
                    "scara batch",
                    a["seconds"],
                    b["seconds"] if b else None,
                    "s",
                    f"{scara_count} x 10 s, {a['diverged']} diverged",
                )
                a = new.task("panda_batch", panda_count)
                single = old.task("panda", args.panda_seconds) if old else None
                estimate = (
                    single["per_second"] * 10.0 * panda_count / int(THREADS) if single else None
                )
                _row(
                    "panda batch",
                    a["seconds"],
                    estimate,
                    "s",
                    f"{panda_count} x 10 s; baseline extrapolated from one Python run",
                )
        finally:
            if old_root:
                subprocess.run(
                    ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old_root)],
                    check=False,
                    capture_output=True,
                )


if __name__ == "__main__":
    main()
