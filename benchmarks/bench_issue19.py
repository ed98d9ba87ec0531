"""Issue 19's table: every row timed for this checkout and for a baseline commit, in this run,
and the SCARA single-run rows also for the loop written by hand (`handwritten_scara.py`).

    python benchmarks/bench_issue19.py [--baseline REV] [--quick] [--only ROW ...]
                                       [--processes N] [--cold-runs N]
    make bench BENCH="issue19 -- --quick"      # the same through benchmarks/run.py

The baseline (default 16dbc0e, the commit issue 19's figures were measured on) is checked
out with `git worktree add` into a temporary folder and run from its own sources
(`PYTHONPATH=<worktree>/src`) with this interpreter and its packages. Each side runs in
child processes with its own kernel folder (`NDOB_KERNEL_DIR`) and numba cache folder
(`NUMBA_CACHE_DIR`), so neither reuses what the other compiled; `NUMBA_NUM_THREADS=2`.
Each row prints both figures, new / baseline (below 1 is faster; for the MuJoCo row a
ratio of ratios, above 1 is better), for the SCARA rows the hand-written loop's figure and
new / hand-written, and issue 19's target. Rows (`--only` names; issue 19's figure before
the work in brackets):

- `cold-reproduce`: `ndob reproduce` in empty kernel and numba cache folders, a new user's
  first run [22.1 s, ~19 s of it compiling; ≤ 8 s]. Unless `--quick`, also the same command
  with numba's caches of the component kernels warm and the composed loops cold (a fresh
  kernel folder: every loop structure is composed and compiled again);
- `panda-compile`: the first `ndob.simulate` of a Panda loop (computed torque, the paper
  observer, friction, a payload; 0.01 s simulated) in a fresh process with empty caches,
  minus the same call again [69 s, machine busy; ≤ 15 s]. Unless `--quick`, also with the
  component kernels' numba caches warm and the composed loop cold;
- `compare`: `ndob compare scenarios/compare_scara.toml` (each side's own file) in empty
  caches [341 s; ≤ 90 s]; skipped by `--quick` unless `--only` names it (a cut-down file
  still takes minutes per side, and would measure something else);
- `warm-reproduce`: `ndob reproduce` with every cache filled, best of 3 [3.35 s; ≤ 2 s];
- `scara-1ms`, `scara-0.25ms`: one 10 s run of the paper's SCARA loop (computed torque,
  the paper observer, Stribeck friction, the 10 N → 5 N payload) at that plant step, warm:
  the whole `ndob.simulate` call, best of 10 in each of `--processes` processes per side
  (alternating; 5, or 2 with `--quick`), the best kept [8.4 ms; ≤ 5.5 ms] and [19.0 ms;
  ≤ 16 ms]. The hand-written loop (4.9 ms and 14.8 ms in the issue) is timed alike, its
  whole call (allocating the record included). The note gives the new side's packing and
  compiled-loop times (`ndob.engine` internals, when present), timed interleaved with the
  whole call;
- `montecarlo`: 10 000 samples of the paper's loop, 10 s at 1 ms plant step, friction scaled
  by U(0.5, 1.5) and payload weights U(5, 15) N then U(2.5, 7.5) N (`bench_engine.py`'s
  batch), through `ndob.simulate_batch` on 2 threads, building the loops included
  [43 s; ≤ 20 s]; `--quick`: 1000 samples;
- `mujoco`: the same loop with MuJoCo stepping the SCARA (`MujocoPlant`, the bundled MJCF,
  RK4, friction applied by ndob; the loop in Python, the controller's compiled role
  functions called from it) against `RigidBodyPlant` on the compiled path, 10 s at
  0.25 ms, both whole `simulate` calls in one process: MuJoCo's time / ndob's, on each
  side [74×; ≥ 100×].

Cold rows run once per side unless `--cold-runs N` (in turn, new then baseline, the least
of each kept): on a machine that others are compiling on, one cold run of identical code
can differ by half between the sides, so the header and the last line give the load
average. `make test`'s fresh-clone row of the issue is not timed here. The whole run takes
about 35 minutes on 2 cores (the cold `compare` about 6 minutes per side); `--quick`
about 8.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from benchkit import best as best_of
from benchkit import side_env, worktree

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: The commit issue 19's "then" figures describe.
BASELINE = "16dbc0e"
THREADS = "2"


class Row(NamedTuple):
    label: str
    unit: str  # "s", "ms" or "x"
    target: str
    hand: bool = False  # timed for the hand-written loop too


ROWS = {
    "cold-reproduce": Row("cold ndob reproduce", "s", "<= 8 s"),
    "panda-compile": Row("first compile, Panda loop", "s", "<= 15 s"),
    "compare": Row("ndob compare, empty caches", "s", "<= 90 s"),
    "warm-reproduce": Row("warm ndob reproduce", "s", "<= 2 s"),
    "scara-1ms": Row("SCARA 10 s run, 1 ms step", "ms", "<= 5.5 ms", hand=True),
    "scara-0.25ms": Row("SCARA 10 s run, 0.25 ms step", "ms", "<= 16 ms", hand=True),
    "montecarlo": Row("SCARA Monte Carlo x 10 s", "s", "<= 20 s"),
    "mujoco": Row("MuJoCo+Python / ndob compiled", "x", ">= 100x"),
}


# --------------------------------------------------------------------------- child side
# Runs inside one side's process (its `ndob` first on the path); public API only, except
# for the optional breakdown of the SCARA run.


def _child_scara(plant_step: float, repeat: int) -> dict[str, Any]:
    import ndob
    from bench_engine import _paper_loop
    from ndob.simulation import SimulationSettings

    plant, controller, reference = _paper_loop(plant_step)
    settings = SimulationSettings(duration=10.0)
    result = ndob.simulate(plant, controller, reference, settings)  # compile or load
    parts: dict[str, Callable[[], Any]] = {
        "seconds": lambda: ndob.simulate(plant, controller, reference, settings)
    }
    try:  # the new engine's parts, when this side has them
        from ndob.engine.run import run_single
        from ndob.engine.spec import pack_loop

        spec = pack_loop(plant, controller, reference, settings)
        parts["pack"] = lambda: pack_loop(plant, controller, reference, settings)
        parts["kernel"] = lambda: run_single(spec)
    except ImportError:
        pass
    # Interleaved, so that a burst of load on the machine hits every part alike.
    best = dict.fromkeys(parts, float("inf"))
    for _ in range(repeat):
        for name, fn in parts.items():
            best[name] = min(best[name], best_of(fn, 1))
    return {**best, "path": str(result.metadata.get("path"))}


def _child_hand(plant_step: float, repeat: int) -> dict[str, Any]:
    import handwritten_scara

    handwritten_scara.simulate(plant_step, 0.01)  # compile or load
    return {"seconds": best_of(lambda: handwritten_scara.simulate(plant_step, 10.0), repeat)}


def _child_panda_compile() -> dict[str, Any]:
    import ndob
    from bench_engine import _panda_loop
    from ndob.simulation import SimulationSettings

    plant, controller, reference = _panda_loop(5e-4)
    settings = SimulationSettings(duration=0.01)
    start = time.perf_counter()
    result = ndob.simulate(plant, controller, reference, settings)
    first = time.perf_counter() - start
    again = best_of(lambda: ndob.simulate(plant, controller, reference, settings), 1)
    return {"seconds": first - again, "path": str(result.metadata.get("path"))}


def _child_montecarlo(count: int) -> dict[str, Any]:
    import ndob
    from bench_engine import _scara_samples

    ndob.simulate_batch(_scara_samples(2), threads=int(THREADS))  # compile or load
    start = time.perf_counter()
    out = ndob.simulate_batch(_scara_samples(count), threads=int(THREADS))
    return {"seconds": time.perf_counter() - start, "diverged": int(out.diverged.sum())}


def _child_mujoco(duration: float, repeat: int) -> dict[str, Any]:
    import ndob
    import ndob.models
    from bench_engine import _paper_loop
    from ndob.simulation import SimulationSettings
    from ndob.simulation.mujoco_plant import MujocoPlant

    rigid, controller, reference = _paper_loop(2.5e-4)
    xml = Path(ndob.models.__file__).parent / "data" / "scara.xml"
    mujoco = MujocoPlant.from_mjcf(
        xml, "tool", rigid.disturbance, timestep=2.5e-4, integrator="rk4", friction="ndob"
    )
    short, settings = SimulationSettings(duration=0.05), SimulationSettings(duration=duration)
    for plant in (rigid, mujoco):  # compile or load
        ndob.simulate(plant, controller, reference, short)
    # The compiled run, 100 times shorter, is timed before and after MuJoCo's: a burst of
    # load on the machine during its few milliseconds would otherwise swing the ratio.
    fast = best_of(lambda: ndob.simulate(rigid, controller, reference, settings), 10)
    slow = best_of(lambda: ndob.simulate(mujoco, controller, reference, settings), repeat)
    fast = min(fast, best_of(lambda: ndob.simulate(rigid, controller, reference, settings), 10))
    path = ndob.simulate(mujoco, controller, reference, short).metadata.get("path")
    return {"ratio": slow / fast, "mujoco": slow, "compiled": fast, "path": str(path)}


def child(task: str, options: dict[str, Any]) -> None:
    tasks: dict[str, Callable[..., dict[str, Any]]] = {
        "scara": _child_scara,
        "hand": _child_hand,
        "panda_compile": _child_panda_compile,
        "montecarlo": _child_montecarlo,
        "mujoco": _child_mujoco,
    }
    out = tasks[task](**options)
    if task != "hand":
        import ndob

        out["ndob"] = ndob.__file__
    print("RESULT " + json.dumps(out), flush=True)


# --------------------------------------------------------------------------- parent side


class Side:
    """One commit's sources and its private cache folders (or the hand-written loop's)."""

    def __init__(self, name: str, root: Path, scratch: Path) -> None:
        self.name, self.root, self.scratch = name, root, scratch
        self.kernels, self.numba = scratch / f"{name}-kernels", scratch / f"{name}-numba"
        self._runs = 0

    def env(self) -> dict[str, str]:
        return side_env(self.root / "src", self.kernels, self.numba, THREADS)

    def clear(self) -> None:
        """Empty kernel and numba cache folders: a new user's first run."""
        for folder in (self.kernels, self.numba):
            shutil.rmtree(folder, ignore_errors=True)

    def fresh_kernels(self) -> Path:
        """Point at a new, empty kernel folder (numba's caches kept); returns the old one."""
        old = self.kernels
        self._runs += 1
        self.kernels = self.scratch / f"{self.name}-kernels-{self._runs}"
        return old

    def out(self, what: str) -> Path:
        self._runs += 1
        return self.scratch / f"{self.name}-{what}-{self._runs}"

    def task(self, task: str, **options: Any) -> dict[str, Any]:
        argv = [sys.executable, str(Path(__file__).resolve()), "--child", task, json.dumps(options)]
        proc = subprocess.run(argv, env=self.env(), capture_output=True, text=True, check=False)
        for line in proc.stdout.splitlines():
            if line.startswith("RESULT "):
                result: dict[str, Any] = json.loads(line[len("RESULT ") :])
                where = result.get("ndob")
                if where is not None and not Path(where).is_relative_to(self.root / "src"):
                    raise RuntimeError(f"{self.name} ran the ndob of {where}, not {self.root}")
                return result
        raise RuntimeError(
            f"{self.name} {task} failed:\n{proc.stdout[-2000:]}{proc.stderr[-4000:]}"
        )

    def command(self, *args: str) -> float:
        """Wall seconds of `python -m ndob ARGS` on this side."""
        start = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "ndob", *args],
            env=self.env(),
            capture_output=True,
            text=True,
            check=False,
        )
        seconds = time.perf_counter() - start
        if proc.returncode != 0:
            raise RuntimeError(f"{self.name} ndob {' '.join(args)} failed:\n{proc.stderr[-4000:]}")
        return seconds


def _shown(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "ms":
        return f"{1e3 * value:.2f} ms"
    if unit == "x":
        return f"{value:.0f}x"
    return f"{value:.2f} s"


def _ratio(a: float | None, b: float | None) -> str:
    return f"{a / b:.2f}" if a is not None and b else "-"


HEADER = (
    f"{'row':<34} {'new':>10} {'baseline':>10} {'new/base':>8} {'hand':>9} {'new/hand':>8} "
    f"{'target':>10}  note"
)


def _print(
    label: str,
    row: Row,
    new: float | None,
    old: float | None,
    hand: float | None = None,
    note: str = "",
) -> None:
    hand_shown = _shown(hand, row.unit) if row.hand else ""
    hand_ratio = _ratio(new, hand) if row.hand else ""
    print(
        f"{label:<34} {_shown(new, row.unit):>10} {_shown(old, row.unit):>10} "
        f"{_ratio(new, old):>8} {hand_shown:>9} {hand_ratio:>8} {row.target:>10}  {note}",
        flush=True,
    )


class Bench:
    def __init__(self, args: argparse.Namespace, sides: list[Side], hand: Side) -> None:
        self.args, self.sides, self.hand = args, sides, hand
        self.quick: bool = args.quick

    def both(self, fn: Callable[[Side], float], runs: int = 1) -> list[float | None]:
        """fn on each side, `runs` times in turn (new, baseline, new, ...), the least of each
        side's; None for a missing baseline."""
        values: list[float | None] = [None, None]
        for _ in range(runs):
            for k, side in enumerate(self.sides):
                seconds = fn(side)
                old = values[k]
                values[k] = seconds if old is None else min(old, seconds)
        return values

    def reproduce(self, names: set[str]) -> None:
        row = ROWS["cold-reproduce"]
        runs = self.args.cold_runs
        cold: list[float | None] = [None, None]
        variant: list[float | None] = [None, None]
        if "cold-reproduce" in names:

            def first_run(side: Side) -> float:
                side.clear()
                return side.command("reproduce", "--out", str(side.out("cold")))

            cold = self.both(first_run, runs)
            if not self.quick:

                def warm_kernels(side: Side) -> float:
                    filled = side.fresh_kernels()
                    seconds = side.command("reproduce", "--out", str(side.out("variant")))
                    side.kernels = filled
                    return seconds

                variant = self.both(warm_kernels, runs)
        warm: list[float | None] = [None, None]
        if "warm-reproduce" in names:

            def best_warm(side: Side) -> float:
                side.command("reproduce", "--out", str(side.out("fill")))  # fill or load
                return min(
                    side.command("reproduce", "--out", str(side.out("warm"))) for _ in range(3)
                )

            warm = self.both(best_warm)
        if "cold-reproduce" in names:
            note = "empty kernel and numba caches"
            if warm[0] is not None and cold[0] is not None:
                parts = [f"{c - w:.1f}" for c, w in zip(cold, warm, strict=True) if c and w]
                note += f"; compiling ~ cold - warm = {' / '.join(parts)} s"
            _print(row.label, row, cold[0], cold[1], note=note)
            if not self.quick:
                _print(
                    "  kernels' caches warm, loops cold", row, *variant, note="fresh kernel folder"
                )
        if "warm-reproduce" in names:
            _print(ROWS["warm-reproduce"].label, ROWS["warm-reproduce"], *warm, note="best of 3")

    def scara(self, key: str, plant_step: float) -> None:
        # Processes alternate between the sides; the best of all counts (a process's speed
        # varies with where its arrays land and with the machine's load).
        runs: dict[str, list[dict[str, Any]]] = {s.name: [] for s in [*self.sides, self.hand]}
        for _ in range(self.args.processes):
            for side in [*self.sides, self.hand]:
                task = "hand" if side is self.hand else "scara"
                runs[side.name].append(side.task(task, plant_step=plant_step, repeat=10))
        best = {name: min(r, key=lambda x: float(x["seconds"])) for name, r in runs.items()}
        new, old = best["new"], best.get("baseline")
        note = f"{new['path']}"
        if "kernel" in new:
            note += f"; new: packing {1e3 * new['pack']:.2f}, loop {1e3 * new['kernel']:.2f} ms"
        _print(
            ROWS[key].label,
            ROWS[key],
            new["seconds"],
            old["seconds"] if old else None,
            best["hand"]["seconds"],
            note,
        )

    def panda(self) -> None:
        row = ROWS["panda-compile"]

        def cold(side: Side) -> float:
            side.clear()
            return float(side.task("panda_compile")["seconds"])

        values = self.both(cold, self.args.cold_runs)
        _print(row.label, row, *values, note="empty caches; first simulate minus the second")
        if not self.quick:

            def warm_kernels(side: Side) -> float:
                side.fresh_kernels()
                return float(side.task("panda_compile")["seconds"])

            values = self.both(warm_kernels, self.args.cold_runs)
            _print("  kernels' caches warm, loop cold", row, *values, note="fresh kernel folder")

    def compare(self) -> None:
        row = ROWS["compare"]
        if self.quick and "compare" not in (self.args.only or ()):
            _print(row.label, row, None, None, note="skipped with --quick (--only compare runs it)")
            return

        def cold(side: Side) -> float:
            scenario = side.root / "scenarios" / "compare_scara.toml"  # each side's own
            side.clear()
            out = str(side.out("compare"))
            return side.command("compare", str(scenario), "--out", out, "--quiet")

        values = self.both(cold, self.args.cold_runs)
        _print(row.label, row, *values, note="the bundled file, each side's own")

    def montecarlo(self) -> None:
        count = 1000 if self.quick else 10_000
        results = [side.task("montecarlo", count=count) for side in self.sides]
        values = [float(r["seconds"]) for r in results] + [None] * (2 - len(results))
        note = f"{count} samples on {THREADS} threads, {results[0]['diverged']} diverged"
        _print(f"SCARA Monte Carlo {count} x 10 s", ROWS["montecarlo"], *values, note=note)

    def mujoco(self) -> None:
        repeat = 1 if self.quick else 3
        results = [side.task("mujoco", duration=10.0, repeat=repeat) for side in self.sides]
        values = [float(r["ratio"]) for r in results] + [None] * (2 - len(results))
        r = results[0]
        note = (
            f"new: MuJoCo {r['mujoco']:.2f} s, compiled {1e3 * r['compiled']:.1f} ms per 10 s "
            "at 0.25 ms (higher is better)"
        )
        _print(ROWS["mujoco"].label, ROWS["mujoco"], *values, note=note)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--baseline", default=BASELINE, help=f"git revision ({BASELINE})")
    parser.add_argument("--quick", action="store_true", help="shrink the long rows")
    parser.add_argument("--only", nargs="+", choices=list(ROWS), help="rows to run")
    parser.add_argument("--processes", type=int, default=None, help="per side, SCARA rows (5)")
    parser.add_argument(
        "--cold-runs", type=int, default=1, help="runs of each cold row per side, in turn (1)"
    )
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], json.loads(args.child[1]))
        return
    if args.processes is None:
        args.processes = 2 if args.quick else 5
    names = set(args.only or ROWS)

    with tempfile.TemporaryDirectory(prefix="ndob-issue19-") as tmp:
        scratch = Path(tmp)
        old_root = worktree(args.baseline, scratch / "baseline")
        sides = [Side("new", ROOT, scratch)]
        if old_root is not None:
            sides.append(Side("baseline", old_root, scratch))
        bench = Bench(args, sides, Side("hand", ROOT, scratch))
        try:
            commit = subprocess.run(
                ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                capture_output=True,
                text=True,
                check=False,
            ).stdout.strip()
            print(
                f"new: {ROOT} ({commit}), baseline: {args.baseline}, {THREADS} threads, "
                f"{os.cpu_count()} cores, python {sys.version.split()[0]}, load average "
                f"{os.getloadavg()[0]:.1f}" + (", --quick" if args.quick else "")
            )
            print(HEADER)
            steps = {
                "reproduce": lambda: bench.reproduce(names),
                "scara-1ms": lambda: bench.scara("scara-1ms", 1e-3),
                "scara-0.25ms": lambda: bench.scara("scara-0.25ms", 2.5e-4),
                "montecarlo": bench.montecarlo,
                "mujoco": bench.mujoco,
                "panda-compile": bench.panda,  # empties the caches: after the warm rows
                "compare": bench.compare,
            }
            for key, step in steps.items():
                wanted = (
                    names & {"cold-reproduce", "warm-reproduce"}
                    if key == "reproduce"
                    else names & {key}
                )
                if not wanted:
                    continue
                try:
                    step()
                except RuntimeError as exc:
                    print(f"{key}: failed: {exc}", flush=True)
            print(
                f"load average at the end {os.getloadavg()[0]:.1f} (a busy machine: rerun, or give --cold-runs 3)"
            )
        finally:
            if old_root is not None:
                subprocess.run(
                    ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old_root)],
                    check=False,
                    capture_output=True,
                )


if __name__ == "__main__":
    main()
