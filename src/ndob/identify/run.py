"""A whole identification run: filter a log, fit on one part, evaluate on the rest.

`run_identification(log, model, split, spec, options, sweep)`:

- filters the log once (`ndob.identify.filtering.prepare`) and computes its regressor once;
- identifies on the fit window and evaluates every friction form on the held-out window
  (RMS of τ − τ̂ per joint, τ and the states filtered alike), and on the fit window;
- with `split.reverse`, identifies again on the held-out window and evaluates on the fit
  window ("both ways round"), for the report only;
- for each cutoff of `sweep`, filters and identifies again (linear friction only) and
  evaluates on its own held-out signals and on the main cutoff's: the filter's effect.

Time is measured from the log's first sample. `split.at` (s) or `split.fraction` (of the
duration) sets the boundary; `fit = "before"` fits on t < at, `"after"` on t ≥ at, `"all"`
on everything (no held-out residual then).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ndob.errors import ConfigError, IdentificationError
from ndob.identify.base import BaseParameters, structural_base
from ndob.identify.filtering import FilterSpec, prepare
from ndob.identify.fit import Identification, IdentifyOptions, identify
from ndob.identify.parameters import BoolArray, FloatArray, layout_of, prior_vector
from ndob.identify.regressor import pin_model_of, predict, regressor
from ndob.identify.signals import Signals
from ndob.identify.threads import single_blas_thread
from ndob.logs.log import RobotLog

FIT_SIDES = ("before", "after", "all")


@dataclass(frozen=True)
class Split:
    """Where the log is cut (s from its first sample, or a fraction) and which side is fit."""

    at: float | None = None
    fraction: float | None = None
    fit: str = "before"
    reverse: bool = False

    def __post_init__(self) -> None:
        if self.fit not in FIT_SIDES:
            raise ConfigError(f"split fit must be one of {', '.join(FIT_SIDES)}, got {self.fit!r}")
        if self.fit != "all" and (self.at is None) == (self.fraction is None):
            raise ConfigError("split: give exactly one of at (s) and fraction")
        if self.fraction is not None and not 0.0 < self.fraction < 1.0:
            raise ConfigError(f"split fraction must be in (0, 1), got {self.fraction!r}")
        if self.fit == "all" and self.reverse:
            raise ConfigError("split: reverse needs a held-out part (fit = 'before' or 'after')")

    def boundary(self, duration: float) -> float:
        """The split time, s from the log's start."""
        at = self.at if self.at is not None else (self.fraction or 0.0) * duration
        if self.fit != "all" and not 0.0 < at < duration:
            raise ConfigError(f"split at {at:g} s is outside the log, which lasts {duration:g} s")
        return float(at)

    def windows(self, t: FloatArray, duration: float) -> tuple[Window, Window | None]:
        """(fit window, held-out window or None) of the sample times t (s from the log's
        start) of a log lasting `duration`."""
        if self.fit == "all":
            return Window(f"all of {t[0]:.6g} ≤ t ≤ {t[-1]:.6g} s", np.ones(t.size, bool)), None
        at = self.boundary(duration)
        before = Window(f"t < {at:.6g} s", t < at)
        after = Window(f"t ≥ {at:.6g} s", t >= at)
        return (before, after) if self.fit == "before" else (after, before)


@dataclass(frozen=True, eq=False)
class Window:
    label: str
    mask: BoolArray

    @property
    def samples(self) -> int:
        return int(np.count_nonzero(self.mask))


def rms(x: FloatArray) -> FloatArray:
    """Root mean square over the first axis: per joint for an (N, n) array."""
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One fit and its residuals: `residual[(form, "fit" | "held-out")]` is RMS per joint."""

    fit: Window
    held: Window | None
    identification: Identification
    residual: dict[tuple[str, str], FloatArray]
    seconds: float


def evaluate(
    model: object,
    signals: Signals,
    matrix: FloatArray,
    fit: Window,
    held: Window | None,
    options: IdentifyOptions,
    base: BaseParameters,
) -> Evaluation:
    """Identify on `fit`, and the RMS residual of every form on both windows."""
    start = time.perf_counter()
    if fit.samples == 0:
        raise IdentificationError(f"the fit window {fit.label} holds no sample of the log")
    if held is not None and held.samples == 0:
        raise IdentificationError(f"the held-out window {held.label} holds no sample of the log")
    ident = identify(model, signals.select(fit.mask), options, matrix[fit.mask], base)
    residual = {}
    for part, window in (("fit", fit), ("held-out", held)):
        if window is None:
            continue
        m = window.mask
        for form in ident.forms:
            residual[(form, part)] = rms(
                signals.tau[m] - ident.predict(matrix[m], signals.dq[m], form)
            )
    return Evaluation(fit, held, ident, residual, time.perf_counter() - start)


@dataclass(frozen=True, eq=False)
class SweepRow:
    """The held-out (or fit) RMS at one cutoff: on its own signals and on the main ones."""

    cutoff: float
    own: FloatArray
    on_main: FloatArray


@dataclass(frozen=True, eq=False)
class IdentifyRun:
    """Everything `ndob identify` reports (module docs)."""

    log: RobotLog
    model: object
    filter: FilterSpec
    split: Split
    options: IdentifyOptions
    signals: Signals
    matrix: FloatArray
    main: Evaluation
    reverse: Evaluation | None
    sweep: list[SweepRow]
    prior_residual: dict[str, FloatArray]
    measured_rms: dict[str, FloatArray]
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def identification(self) -> Identification:
        return self.main.identification


def run_identification(
    log: RobotLog,
    model: object,
    split: Split,
    spec: FilterSpec,
    options: IdentifyOptions,
    sweep: tuple[float, ...] = (),
) -> IdentifyRun:
    """The run of the module docs, with one BLAS thread (`ndob.identify.threads`)."""
    with single_blas_thread():
        return _run(log, model, split, spec, options, sweep)


def _run(
    log: RobotLog,
    model: object,
    split: Split,
    spec: FilterSpec,
    options: IdentifyOptions,
    sweep: tuple[float, ...],
) -> IdentifyRun:
    clock = time.perf_counter()
    seconds: dict[str, float] = {}
    pm = pin_model_of(model)
    layout = layout_of(pm)
    if log.n_joints != layout.n_joints:
        raise IdentificationError(
            f"the log has {log.n_joints} joints but the model has {layout.n_joints}"
        )
    signals = prepare(log, spec)
    matrix = regressor(model, signals, layout, options.coulomb_epsilon)
    seconds["filter and regressor"] = time.perf_counter() - clock
    base = structural_base(
        model,
        layout,
        options.coulomb_epsilon,
        np.random.default_rng(options.seed),
        options.rank_tolerance,
    )
    fit, held = split.windows(signals.time, log.duration)
    main = evaluate(model, signals, matrix, fit, held, options, base)
    seconds["identification"] = main.seconds
    reverse = None
    if split.reverse and held is not None:
        reverse = evaluate(model, signals, matrix, held, fit, options, base)
        seconds["reverse identification"] = reverse.seconds
    prior = prior_vector(pm)
    parts = {"fit": fit} if held is None else {"fit": fit, "held-out": held}
    prior_residual = {
        k: rms(signals.tau[w.mask] - predict(matrix[w.mask], prior)) for k, w in parts.items()
    }
    measured = {k: rms(signals.tau[w.mask]) for k, w in parts.items()}
    rows = []
    start = time.perf_counter()
    linear = IdentifyOptions(**{**options.__dict__, "forms": ("viscous_coulomb",)})
    judged = held if held is not None else fit
    for cutoff in sweep:
        other = prepare(log, FilterSpec(cutoff, spec.order, spec.trim_seconds))
        other_matrix = regressor(model, other, layout, options.coulomb_epsilon)
        result = evaluate(model, other, other_matrix, fit, held, linear, base)
        theta = result.identification.theta
        on_main = rms(signals.tau[judged.mask] - predict(matrix[judged.mask], theta))
        own = result.residual[("viscous_coulomb", "held-out" if held is not None else "fit")]
        rows.append(SweepRow(float(cutoff), own, on_main))
    if sweep:
        seconds["filter sweep"] = time.perf_counter() - start
    seconds["total"] = time.perf_counter() - clock
    return IdentifyRun(
        log,
        model,
        spec,
        split,
        options,
        signals,
        matrix,
        main,
        reverse,
        rows,
        prior_residual,
        measured,
        seconds,
    )
