"""Cost of the online estimator and of a replay, against today's Python observer calls.

    python benchmarks/bench_online.py [--updates 20000] [--repeat 5] [--hour-seconds 3600]

For the 7-joint Panda (bundled URDF), per update, best of `--repeat`:

- baseline: `Observer.step(state, sample, tau, dt)` + `Observer.estimate(state, sample, dt)`
  from Python, a `Sample` per instant (the only online use before `ndob.online`);
- `Estimator.update(q, dq, tau)` from Python (targets: ≤ 5 µs momentum, ≤ 10 µs paper);
- the compiled step inside a compiled loop: the compiled replay loop's time per sample
  over a log of `--updates` samples (target ≤ 1 µs), the same model evaluations and
  kernels, called directly; then the whole `replay()` call per sample (its validation,
  packing and result assembly included).

Every row gives its ratio to the baseline of the same observer, measured in the same run.
Then the real Panda log (21 s, `../shared/data/panda_excitation`, ticks time base) through
every registered observer kind at ω = 20 rad/s in one `replay` call, warm (skipped, saying
why, where the data are absent), and one replay row: a generated one-hour 7-joint 1 kHz log through the momentum observer,
in a child process, wall time (target ≤ 30 s) and the child's peak RSS (target ≤ 2 GB).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np

from benchkit import best as best_of
from ndob.logs import RobotLog
from ndob.logs.replay import replay, replay_module
from ndob.logs.replay_spec import pack_replay
from ndob.models import load
from ndob.observers import MomentumObserver, PaperObserver
from ndob.online import Estimator
from ndob.sample import Sample

PERIOD = 1e-3


def _log(model: object, count: int, seed: int = 0) -> RobotLog:
    """Smooth joint motion (sums of sines) with torques of the right size; no contacts."""
    rng = np.random.default_rng(seed)
    t = np.arange(count) * PERIOD
    n = 7
    freq = rng.uniform(0.1, 0.5, n)
    amp = rng.uniform(0.2, 0.6, n)
    q = amp * np.sin(2 * np.pi * freq * t[:, None])
    dq = amp * 2 * np.pi * freq * np.cos(2 * np.pi * freq * t[:, None])
    tau = 5.0 * np.sin(2 * np.pi * 0.3 * t[:, None] + np.arange(n))
    names = model.joint_names  # type: ignore[attr-defined]
    return RobotLog(t, q, tau, names, dq=dq, source="generated", period=PERIOD)


def observer_rows(
    label: str, observer: Any, model: Any, log: RobotLog, repeat: int
) -> list[tuple[str, float, float]]:
    """The three rows of one observer (module docs)."""
    updates = log.n_samples
    zero = np.zeros(7)
    samples = [
        Sample(float(log.time[k]), log.q[k], log.dq[k], zero, log.q[k], log.dq[k], zero)
        for k in range(min(updates, 2000))
    ]
    first = observer.initial_state(samples[0], PERIOD)

    def baseline() -> None:
        x = first
        for k, s in enumerate(samples):
            observer.estimate(x, s, PERIOD)
            x = observer.step(x, s, log.tau[k], PERIOD)

    per_base = best_of(baseline, repeat) / len(samples)
    estimator = Estimator(model, observer, PERIOD)
    rows_q = [np.ascontiguousarray(v) for v in log.q]
    rows_dq = [np.ascontiguousarray(v) for v in log.dq]  # type: ignore[union-attr]
    rows_tau = [np.ascontiguousarray(v) for v in log.tau]
    estimator.reset(rows_q[0], rows_dq[0])
    estimator.update(rows_q[0], rows_dq[0], rows_tau[0])  # compiled before timing

    def online() -> None:
        estimator.reset(rows_q[0], rows_dq[0])
        update = estimator.update
        for k in range(updates):
            update(rows_q[k], rows_dq[k], rows_tau[k])

    per_online = best_of(online, repeat) / updates
    spec = pack_replay(model, observer, None, label)
    module = replay_module(spec, "compiled")
    n = log.n_joints
    arrays = (log.time, log.q, log.dq, log.tau, log.q, log.dq)
    args = (spec.ints, spec.floats, spec.work(), *(np.ascontiguousarray(a) for a in arrays))
    tail = (False, np.zeros((updates, 0)), np.zeros((updates, n)), np.zeros((updates, n)))
    module.replay_loop(*args, *tail)  # compiled / loaded before timing
    per_loop = best_of(lambda: module.replay_loop(*args, *tail), repeat) / updates
    replay(log, model, {label: observer})
    per_call = best_of(lambda: replay(log, model, {label: observer}), repeat) / updates
    return [
        (f"{label}: Observer.step + estimate (baseline)", per_base, 1.0),
        (f"{label}: Estimator.update from Python", per_online, per_online / per_base),
        (f"{label}: compiled step in a compiled loop", per_loop, per_loop / per_base),
        (f"{label}: whole replay() call, per sample", per_call, per_call / per_base),
    ]


def online_rows(updates: int, repeat: int) -> list[tuple[str, float, float]]:
    model = load("panda")
    log = _log(model, updates)
    rows = []
    for label, observer in (
        ("momentum", MomentumObserver.from_bandwidth(model, 20.0)),
        ("paper", PaperObserver.from_bandwidth(model, 20.0)),
    ):
        rows += observer_rows(label, observer, model, log, repeat)
    return rows


def panda_log_row(repeat: int) -> str:
    """The 21 s Panda log through every registered observer kind, one call, best of `repeat`."""
    from ndob.logs import data_dir, load_panda_excitation
    from ndob.registry import default

    folder = data_dir() / "panda_excitation"
    if not folder.is_dir():
        return f"replay, Panda log: skipped ({folder} is absent; set NDOB_DATA_DIR)"
    model = load("panda")
    log = load_panda_excitation(folder, time_base="ticks")
    kinds = [name for name in default().names("observer") if name != "none"]
    replay(log, model, kinds, bandwidth=20.0)  # compiled / loaded before timing
    seconds = best_of(lambda: replay(log, model, kinds, bandwidth=20.0), repeat)
    return (
        f"replay, Panda log ({log.n_samples} samples, {log.duration:.1f} s), "
        f"{len(kinds)} observers in one call: {seconds:.3f} s "
        f"({seconds / len(kinds) / log.n_samples * 1e6:.2f} µs per sample and observer)"
    )


def hour_child(seconds: float) -> None:
    """(in the child) replay a generated log of `seconds` at 1 kHz; print time and RSS."""
    model = load("panda")
    observer = MomentumObserver.from_bandwidth(model, 20.0)
    warm = _log(model, 100)
    replay(warm, model, {"m": observer})  # compile / load before timing
    log = _log(model, int(seconds / PERIOD))
    start = time.perf_counter()
    replay(log, model, {"m": observer})
    elapsed = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # kB → GB
    print(f"{elapsed:.3f} {peak:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--hour-seconds", type=float, default=3600.0)
    parser.add_argument("--child", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        hour_child(args.child)
        return
    print(f"{'Panda, 7 joints, per update':<48} {'µs':>9} {'× baseline':>11}")
    for label, seconds, ratio in online_rows(args.updates, args.repeat):
        print(f"{label:<48} {seconds * 1e6:9.2f} {ratio:11.3f}")
    print(panda_log_row(args.repeat))
    out = subprocess.run(
        [sys.executable, __file__, "--child", str(args.hour_seconds)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    elapsed, peak = float(out[-2]), float(out[-1])
    hours = args.hour_seconds / 3600.0
    print(
        f"replay, momentum, {hours:g} h of 7 joints at 1 kHz: {elapsed:.1f} s "
        f"(target ≤ 30 s), peak RSS {peak:.2f} GB (target ≤ 2 GB)"
    )


if __name__ == "__main__":
    main()
