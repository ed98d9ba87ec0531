"""`plot()` of every result: the lines and bars carry the result's own numbers, one panel per
joint (or law) asked for, labels with units, and a clear refusal of what a result lacks.

The results are built here from known arrays (no simulation), so each figure is compared
with the numbers it was given; one batch is simulated to check the joint labels it carries.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from ndob.errors import ConfigError
from ndob.results import SimulationResult
from ndob.simulation.run import BatchResult

NAMES = ("q1", "q2", "q3")
KINDS = ("revolute", "revolute", "prismatic")


@pytest.fixture(autouse=True)
def _close_figures():  # type: ignore[no-untyped-def]
    yield
    plt.close("all")


def simulation(observer: str = "PaperObserver", samples: int = 401) -> SimulationResult:
    t = np.linspace(0.0, 2.0, samples)
    wave = np.column_stack([np.sin((j + 1) * t) for j in range(3)])
    return SimulationResult(
        t=t,
        q=0.9 * wave,
        dq=np.zeros_like(wave),
        q_d=wave,
        dq_d=np.zeros_like(wave),
        tau=3.0 * wave,
        tau_d=np.cos(t)[:, None] * np.array([1.0, 2.0, 3.0]),
        tau_hat=0.8 * np.cos(t)[:, None] * np.array([1.0, 2.0, 3.0]),
        lyapunov=np.full(samples, np.nan),
        joint_names=NAMES,
        joint_kinds=KINDS,
        metadata={"observer": observer},
    )


def lines_by_label(ax) -> dict[str, tuple[np.ndarray, np.ndarray]]:  # type: ignore[no-untyped-def]
    return {ln.get_label(): (ln.get_xdata(), ln.get_ydata()) for ln in ax.get_lines()}


def test_a_simulation_draws_q_qd_tau_d_and_its_estimate_per_joint() -> None:
    result = simulation()
    fig, axes = result.plot()
    assert isinstance(fig, Figure) and axes.shape == (3, 2)
    for j in range(3):
        pos = lines_by_label(axes[j, 0])
        np.testing.assert_array_equal(pos["reference $q_d$"][0], result.t)
        np.testing.assert_array_equal(pos["reference $q_d$"][1], result.q_d[:, j])
        np.testing.assert_array_equal(pos["q"][1], result.q[:, j])
        dist = lines_by_label(axes[j, 1])
        np.testing.assert_array_equal(dist["true $\\tau_d$"][1], result.tau_d[:, j])
        np.testing.assert_array_equal(dist["estimate $\\hat\\tau_d$"][1], result.tau_hat[:, j])
    assert [ax.get_ylabel() for ax in axes[:, 0]] == ["q1 [rad]", "q2 [rad]", "q3 [m]"]
    assert [ax.get_ylabel() for ax in axes[:, 1]] == ["q1 [N·m]", "q2 [N·m]", "q3 [N]"]
    assert axes[-1, 0].get_xlabel() == "time [s]"


def test_a_joint_selection_draws_those_joints_in_that_order() -> None:
    result = simulation()
    _, axes = result.plot(joints=["q3", 0])
    assert axes.shape == (2, 2)
    np.testing.assert_array_equal(lines_by_label(axes[0, 0])["q"][1], result.q[:, 2])
    np.testing.assert_array_equal(
        lines_by_label(axes[1, 1])["true $\\tau_d$"][1], result.tau_d[:, 0]
    )
    _, only = result.plot(show=["disturbance"])
    assert only.shape == (3, 1) and only[0, 0].get_ylabel() == "q1 [N·m]"


def test_a_long_run_is_drawn_from_its_extremes() -> None:
    result = simulation(samples=20001)
    _, axes = result.plot(joints=[1])
    x, y = lines_by_label(axes[0, 0])["q"]
    assert x.size == 2000  # decimated: the min and max of each of 1000 buckets
    assert y.max() == result.q[:, 1].max() and y.min() == result.q[:, 1].min()


def test_without_an_observer_only_positions_and_asking_for_the_estimate_is_refused() -> None:
    result = simulation(observer="NoObserver")
    _, axes = result.plot()
    assert axes.shape == (3, 1)
    with pytest.raises(ConfigError, match="no observer ran in this result"):
        result.plot(show=["disturbance"])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joints": ["q9"]}, r"no joint named 'q9'; the joints are q1, q2, q3"),
        ({"joints": [3]}, r"index 3 is not in 0\.\.2"),
        ({"joints": []}, "the selection is empty"),
        ({"show": ["velocity"]}, "'velocity' is not a panel; choose among position, disturbance"),
    ],
)
def test_bad_plot_arguments_are_refused_by_name(kwargs, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match=match):
        simulation().plot(**kwargs)


def test_a_figure_given_is_drawn_into_and_one_with_axes_is_refused() -> None:
    fig = plt.figure()
    drawn, _ = simulation().plot(fig=fig)
    assert drawn is fig and len(fig.axes) == 6
    with pytest.raises(ConfigError, match="fig already has axes"):
        simulation().plot(fig=fig)


# ----------------------------------------------------------------------------- batches


def batch(samples: int = 200) -> BatchResult:
    rng = np.random.default_rng(7)
    metric = {
        "rms_error": np.exp(rng.normal([-6.0, -3.0, -1.0], [0.1, 1.5, 0.05], (samples, 3))),
        "max_error": rng.uniform(0.0, 1.0, (samples, 3)),
        "steady_state_error": rng.uniform(-1.0, 1.0, (samples, 3)),
        "disturbance_rms_error": rng.uniform(1.0, 2.0, (samples, 3)),
        "control_effort": rng.uniform(1.0, 2.0, (samples, 3)),
    }
    diverged = np.zeros(samples, dtype=bool)
    diverged[:5] = True
    return BatchResult(
        **metric,
        diverged=diverged,
        recorded=np.full(samples, 100),
        errors=tuple("diverged" if d else None for d in diverged),
        joint_names=NAMES,
        joint_kinds=KINDS,
    )


def test_a_batch_draws_one_histogram_per_joint_of_its_finished_samples() -> None:
    result = batch()
    _, axes = result.plot("rms_error")
    assert axes.shape == (3,)
    for j, ax in enumerate(axes):
        heights = [p.get_height() for p in ax.patches]
        assert sum(heights) == 195  # the 5 diverged samples are left out
        values = result.rms_error[~result.diverged, j]
        left = min(p.get_x() for p in ax.patches)
        right = max(p.get_x() + p.get_width() for p in ax.patches)
        assert left == pytest.approx(values.min()) and right == pytest.approx(values.max())
        assert ax.get_xscale() == "log"  # every value positive
    assert [ax.get_xlabel() for ax in axes] == [
        "q1: RMS tracking error [rad]",
        "q2: RMS tracking error [rad]",
        "q3: RMS tracking error [m]",
    ]
    _, effort = result.plot("control_effort", joints=["q3"])
    assert effort.shape == (1,) and effort[0].get_xlabel() == "q3: RMS torque [N]"
    _, signed = result.plot("steady_state_error")
    assert signed[0].get_xscale() == "linear"  # negative values: linear bins


def test_log_axis_labels_are_few_and_do_not_overlap() -> None:
    """The sweep's histograms labelled matplotlib's minor ticks when a metric spans less than
    a decade (0.42 to 0.57: '4.2×10⁻¹ 4.4×10⁻¹ ...', overlapping). Each panel here has at
    most five labels, at least two, none overlapping another."""
    fig, axes = batch(400).plot("rms_error")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    for ax in axes:
        labels = [t for t in ax.get_xticklabels(which="both") if t.get_text()]
        shown = [t for t in labels if ax.get_xlim()[0] <= t.get_position()[0] <= ax.get_xlim()[1]]
        assert 2 <= len(shown) <= 5, [t.get_text() for t in shown]
        boxes = sorted((t.get_window_extent(renderer) for t in shown), key=lambda b: b.x0)
        for a, b in zip(boxes, boxes[1:], strict=False):
            assert a.x1 < b.x0, (ax.get_xlabel(), [t.get_text() for t in shown])


def test_a_batch_refuses_an_unknown_metric_and_a_batch_with_no_finished_sample() -> None:
    with pytest.raises(ConfigError, match="'tracking' is not a per-sample metric of a batch"):
        batch().plot("tracking")
    dead = batch(4)
    gone = BatchResult(**{**dead.__dict__, "diverged": np.ones(4, dtype=bool)})
    with pytest.raises(ConfigError, match="every one of the 4 samples diverged"):
        gone.plot()


def test_a_simulated_batch_carries_its_joints_names_and_kinds() -> None:
    from loop_cases import case
    from ndob.simulation.run import simulate_batch

    loop = case("scara-paper-corrected")
    result = simulate_batch([loop, loop], threads=1)
    assert result.joint_names == ("q1", "q2", "q3", "q4")
    assert result.joint_kinds == ("revolute", "revolute", "prismatic", "revolute")
    _, axes = result.plot("max_error", joints=[2])
    assert axes[0].get_xlabel() == "q3: maximum tracking error [m]"


# ----------------------------------------------------------------------------- comparisons


COMPARE = """
[scenario]
name = "bars"
[simulation]
duration = 0.5
[plant]
model = "planar2r"
[controller]
model = "planar2r"
law = "computed_torque"
kp = 100.0
kv = 20.0
[reference]
kind = "sinusoid"
amplitude = [0.3, 0.2]
frequency = [0.5, 0.7]
[cases.dob]
observer = "momentum"
[compare]
observers = ["none", "momentum"]
laws = ["computed_torque", "pd_gravity"]
noise_levels = [0.0, 1.0]
settle = 0.1
[compare.cases.quiet]
terms = []
[compare.cases.step]
terms = [{ kind = "step", time = 0.2, before = 0.0, after = [2.0, 1.0] }]
"""


def comparison(tmp_path):  # type: ignore[no-untyped-def]
    from ndob.compare import ComparisonResult, parse_design
    from ndob.compare.metrics import METRICS
    from ndob.scenario import load_scenario

    path = tmp_path / "bars.toml"
    path.write_text(COMPARE)
    design = parse_design(load_scenario(path))
    rows = []
    for law in ("computed_torque", "pd_gravity"):
        for k, observer in enumerate(("none", "momentum")):
            for c, case in enumerate(("quiet", "step")):
                for noise in (0.0, 1.0):
                    row = {"disturbance": case, "noise": noise, "observer": observer,
                           "law": law, "method": f"{observer}+{law}"}  # fmt: skip
                    for m in METRICS:
                        row[f"{m}_mean"] = 1.0 + k + 10 * c + 100 * noise + (law == "pd_gravity")
                        row[f"{m}_ci95"] = 0.1 * (1 + k + c)
                    rows.append(row)
    return ComparisonResult(pd.DataFrame(), pd.DataFrame(rows), pd.DataFrame(), design)


def test_a_comparison_draws_bars_of_the_means_with_their_confidence_intervals(tmp_path) -> None:  # type: ignore[no-untyped-def]
    result = comparison(tmp_path)
    fig, axes = result.plot("estimation_rmse")
    assert axes.shape == (2,)  # one panel per law
    for ax, law_offset in zip(axes, (0.0, 1.0), strict=True):
        heights = sorted(p.get_height() for p in ax.patches)
        # the largest noise level (1.0) by default; observers k = 0, 1; cases c = 0, 1
        expected = sorted(1 + k + 10 * c + 100 + law_offset for k in (0, 1) for c in (0, 1))
        assert heights == pytest.approx(expected)
        spans = sorted(
            float(np.ptp(seg[:, 1]))
            for coll in ax.collections
            for seg in coll.get_segments()  # type: ignore[attr-defined]
        )
        assert spans == pytest.approx(sorted(2 * 0.1 * (1 + k + c) for k in (0, 1) for c in (0, 1)))
        assert ax.get_ylabel() == "estimation_rmse [N·m|N]"
    fig.canvas.draw()
    assert [t.get_text() for t in axes[-1].get_xticklabels()] == ["quiet", "step"]
    quiet, _ = result.plot("tracking_rms", noise=0.0)
    assert sorted(p.get_height() for p in quiet.axes[0].patches) == pytest.approx([1, 2, 11, 12])
    with pytest.raises(ConfigError, match="noise: 0.5 is not a noise level .* levels are 0, 1"):
        result.plot(noise=0.5)
    with pytest.raises(ConfigError, match="'delay' is not a comparison metric"):
        result.plot("delay")


# ----------------------------------------------------------------------------- replays


def replay_result():  # type: ignore[no-untyped-def]
    from ndob.logs.replay_result import ReplayResult

    t = 1000.0 + np.linspace(0.0, 4.0, 801)  # a log's own clock
    tau = np.column_stack([np.sin(t), np.cos(t), 0.1 * t])
    return ReplayResult(
        t=t,
        tau=tau,
        tau_hat={"momentum": 0.5 * tau, "paper": 0.25 * tau},
        dq=np.zeros_like(tau),
        joint_names=NAMES,
        joint_kinds=KINDS,
    )


def test_a_replay_draws_the_measured_torque_and_every_estimate_per_joint() -> None:
    result = replay_result()
    _, axes = result.plot()
    assert axes.shape == (3,)
    for j, ax in enumerate(axes):
        lines = lines_by_label(ax)
        np.testing.assert_allclose(lines["measured τ"][0], result.t - result.t[0])
        np.testing.assert_array_equal(lines["measured τ"][1], result.tau[:, j])
        for name in ("momentum", "paper"):
            np.testing.assert_array_equal(lines[f"τ̂ {name}"][1], result.tau_hat[name][:, j])
    assert [ax.get_ylabel() for ax in axes] == ["q1 [N·m]", "q2 [N·m]", "q3 [N]"]
    assert axes[-1].get_xlabel() == "t − t₀ [s]"


def test_a_replay_with_detections_draws_thresholds_and_contacts() -> None:
    from ndob.analysis.calibration import Calibration
    from ndob.analysis.collision import Detector
    from ndob.logs.replay_detect import Contact, ContactReport

    result = replay_result()
    report = ContactReport(
        observer="momentum",
        joints=(2,),
        calibration=Calibration(Detector((0.4,)), "quantile", 0, 1.0),
        false_alarms=(),
        contacts=(Contact(1001.0, 1001.5, (2,), 3.0),),
    )
    _, axes = result.plot(joints=["q1", "q2"], detection={"momentum": report})
    watched = axes[1]
    levels = sorted(ln.get_ydata()[0] for ln in watched.get_lines() if ln.get_linestyle() == "--")
    assert levels == [-0.4, 0.4]
    (span,) = watched.patches
    start, width = span.get_x(), span.get_width()  # type: ignore[attr-defined]
    assert (start, start + width) == pytest.approx((1.0, 1.5))  # from the log's start
    assert not axes[0].patches  # q1 is not watched
    with pytest.raises(ConfigError, match="'fast' is not an observer of this replay"):
        result.plot(detection={"fast": report})


def test_the_results_import_no_plotting_library_until_plot_is_called() -> None:
    import subprocess
    import sys

    code = (
        "import sys, ndob, ndob.results, ndob.simulation, ndob.logs.replay_result, "
        "ndob.compare, ndob.io.html; "
        "print([m for m in ('matplotlib', 'markdown_it') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
