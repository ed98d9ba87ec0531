"""Write an identification run: `report.md`, Parquet tables, `model.urdf`, `friction.toml`.

Files, all below the output folder and written atomically under its lock
(`ndob.io.files.OutputFolder`):

- `report.md`: the log, time base, filter, split and every option; the RMS residual per
  joint on the fit and held-out parts for each friction form (and the prior model's), both
  ways round when asked; the filter sweep; the data check (base parameters, what is
  unseen, condition number); the consistency check (the smallest eigenvalue of every
  pseudo-inertia: prior, least squares, identified); the base parameters with standard
  errors; the bodies and the friction found;
- `parameters.parquet`, `base_parameters.parquet`, `residuals.parquet`, `torques.parquet`
  (`ndob.identify.frames`);
- `model.urdf` (`ndob.identify.urdf`, viscous and Coulomb friction in `<dynamics>`) and
  `friction.toml` (`ndob.identify.tables`): `load_identified(out/"model.urdf")` loads both;
- `figures/torques.png` (measured and predicted τ per joint, held-out part shaded),
  `figures/residuals.png` (τ − τ̂ per joint and form) and,
  with a sweep, `figures/filter.png` (held-out RMS per joint against the cutoff).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ndob.identify.frames import (
    base_frame,
    friction_file,
    parameters_frame,
    residual_frame,
    torques_frame,
)
from ndob.identify.friction import FORM_PARAMETERS
from ndob.identify.run import Evaluation, IdentifyRun
from ndob.identify.tables import friction_text
from ndob.identify.urdf import identified_model, urdf_text
from ndob.io.files import OutputFolder


def _row(label: str, values: np.ndarray, digits: int = 3) -> str:
    return f"| {label} | " + " | ".join(f"{v:.{digits}f}" for v in values) + " |"


def _header(names: tuple[str, ...], first: str) -> list[str]:
    return [f"| {first} | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]


def _residual_table(run: IdentifyRun, ev: Evaluation, title: str) -> list[str]:
    names = tuple(str(k + 1) for k in range(run.log.n_joints))
    lines = [f"### {title}", "", f"Fit on {ev.fit.label} ({ev.fit.samples} samples)"]
    if ev.held is not None:
        lines[-1] += f", evaluated on {ev.held.label} ({ev.held.samples} samples)."
    lines += ["", *_header(names, "RMS residual per joint (N·m)")]
    parts = ("held-out", "fit") if ev.held is not None else ("fit",)
    for part in parts:
        for form in ev.identification.forms:
            lines.append(_row(f"{form}, {part}", ev.residual[(form, part)]))
    if ev is run.main:
        for part, values in run.prior_residual.items():
            lines.append(_row(f"prior model (no friction), {part}", values))
        for part, values in run.measured_rms.items():
            lines.append(_row(f"RMS of measured τ, {part}", values))
    return [*lines, ""]


def _options(run: IdentifyRun) -> list[str]:
    o = run.options
    c = o.consistency
    info = run.signals.info
    log = run.log
    return [
        f"- log: `{log.source}`, {log.n_samples} samples over {log.duration:.6g} s, time base "
        f"`{log.time_base}`; t is measured from the first sample",
        f"- grid: period {info['grid_period']:g} s ({info['grid_period_source']}), "
        f"{info['grid_points']} points, {info['interpolated_points']} interpolated (largest "
        f"gap {info['largest_gap']} points; linear interpolation, never fitted)",
        f"- filter: {run.filter.describe()}; q̇: {info['velocity']}",
        f"- split: {run.main.fit.label} fitted"
        + (f", {run.main.held.label} held out" if run.main.held else "")
        + ("; reversed as well" if run.reverse else ""),
        f"- regressor: Pinocchio computeJointTorqueRegressor + armature, viscous, Coulomb "
        f"(s(q̇) = {'sgn(q̇)' if o.coulomb_epsilon == 0 else f'tanh(q̇ / {o.coulomb_epsilon:g} rad/s)'}"
        "), offset",
        f"- rank tolerance {o.rank_tolerance:g} (relative); min_motion {o.min_motion:g}; "
        f"on_rank_deficiency = {o.on_rank_deficiency!r}; seed {o.seed}",
        f"- consistency: solver {c.solver}, prior_weight λ = {c.prior_weight:g}, "
        f"min_link_mass {c.min_link_mass:g} kg, max_total_mass "
        f"{'none' if c.max_total_mass is None else f'{c.max_total_mass:g} kg'}",
        f"- friction forms: {', '.join(o.forms)}",
    ]


def _sweep(run: IdentifyRun) -> list[str]:
    if not run.sweep:
        return []
    names = tuple(str(k + 1) for k in range(run.log.n_joints))
    part = "held-out" if run.main.held is not None else "fit"
    lines = [
        "## Filter effect",
        "",
        f"The linear model identified at each cutoff; {part} RMS residual per joint (N·m), "
        f"against τ filtered at the same cutoff, and on the {run.filter.cutoff:g} Hz signals "
        "of the main fit (same model, the main evaluation's filter).",
        "",
        *_header(names, "cutoff"),
    ]
    for row in run.sweep:
        lines.append(_row(f"{row.cutoff:g} Hz, same filter", row.own))
        lines.append(_row(f"{row.cutoff:g} Hz, on {run.filter.cutoff:g} Hz signals", row.on_main))
    return [*lines, ""]


def _checks(run: IdentifyRun) -> list[str]:
    ident = run.identification
    base = ident.base
    check = ident.check
    unseen = ", ".join(base.unseen_names) or "none"
    lines = [
        "## Data check",
        "",
        f"- base parameters: {base.rank} of {ident.layout.size} standard parameters "
        f"(QR with column pivoting, tolerance {base.tolerance:g});",
        f"- standard parameters no torque depends on (kept at the prior): {unseen};",
        f"- condition number of the column-scaled base regressor on the fit part: "
        f"{check.condition:.4g}; {check.rows} equations;",
        "- base parameters this log cannot see: "
        + (", ".join(base.expression(k, 3) for k in check.unseen) or "none")
        + (f"; still joints: {', '.join(check.still_joints)}" if check.still_joints else ""),
        f"- residual weights σ_j (N·m): {', '.join(f'{s:.3g}' for s in ident.wls.sigma)}; "
        f"s² = {ident.wls.scale2:.4g}; integrated autocorrelation time of the weighted "
        f"residual τ_int = {ident.wls.correlation_time:.1f} samples, so the white-residual "
        f"standard errors below are optimistic by about √τ_int = "
        f"{np.sqrt(max(ident.wls.correlation_time, 1.0)):.1f} (both are listed)",
        "",
        "## Consistency check",
        "",
        f"Solver {ident.consistent.solver}: status {ident.consistent.status} in "
        f"{ident.consistent.seconds:.2f} s; final projection onto the PSD cone moved θ by at "
        f"most {ident.consistent.projection:.2g}. Smallest eigenvalue of each body's "
        "pseudo-inertia J (kg·m²; ≥ 0 is physically consistent):",
        "",
        *_header(ident.layout.link_names, "θ"),
    ]
    for label, values in ident.min_eigenvalues().items():
        lines.append("| " + label + " | " + " | ".join(f"{v:.3g}" for v in values) + " |")
    return [*lines, ""]


def _parameters(run: IdentifyRun) -> list[str]:
    ident = run.identification
    frame = base_frame(ident)
    lines = [
        "## Base parameters",
        "",
        "| # | base parameter | least squares | std. error (white / correlated) | identified |",
        "|---|---|---|---|---|",
    ]
    for r in frame.itertuples():
        lines.append(
            f"| {r.base} | {r.expression} | {r.least_squares:.5g} | "
            f"{r.std_error:.2g} / {r.std_error_correlated:.2g} | {r.identified:.5g} |"
        )
    layout = ident.layout
    lines += ["", "## Bodies", "", "| body | prior mass (kg) | mass | centre of mass (m) |"]
    lines.append("|---|---|---|---|")
    for i, link in enumerate(layout.link_names):
        p, t = ident.prior[layout.body(i)], ident.theta[layout.body(i)]
        com = ", ".join(f"{x:.4f}" for x in t[1:4] / t[0])
        lines.append(f"| {link} | {p[0]:.4g} | {t[0]:.4g} | {com} |")
    lines += ["", "## Friction (per joint)", ""]
    names = layout.joint_names
    theta = ident.theta
    lines += _header(names, "parameter")
    for group in ("armature", "viscous", "coulomb", "offset"):
        lines.append(_row(f"{group} (linear fit)", theta[layout.group(group)], 4))
    for form, joints in ident.friction.items():
        for i, key in enumerate(FORM_PARAMETERS[form]):
            lines.append(_row(f"{form} {key}", np.array([j.params[i] for j in joints]), 4))
        lines.append(_row(f"{form} offset", np.array([j.offset for j in joints]), 4))
    return [*lines, ""]


def report_text(run: IdentifyRun) -> str:
    """The identification's `report.md`: options, residual tables (main fit and, if asked,
    reversed), the filter sweep, the checks, the parameters and where the time went."""
    lines = ["# Identification", "", *_options(run), "", "## Residuals", ""]
    lines += _residual_table(run, run.main, "Main fit")
    if run.reverse is not None:
        lines += _residual_table(run, run.reverse, "Reversed (both ways round)")
    lines += _sweep(run) + _checks(run) + _parameters(run)
    lines += ["## Time", ""] + [f"- {k}: {v:.2f} s" for k, v in run.seconds.items()]
    return "\n".join(lines) + "\n"


def _torque_figure(run: IdentifyRun, folder: OutputFolder) -> list[Path]:
    import matplotlib.pyplot as plt

    from ndob.io.figures import decimated, save_figure

    sig = run.signals
    n = sig.n_joints
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.7 * n + 0.6), sharex=True, squeeze=False)
    held = run.main.held
    for j, joint in enumerate(sig.joint_names):
        ax = axes[j][0]
        ax.plot(*decimated(sig.time, sig.tau[:, j]), color="0.5", lw=1.0, label="measured τ")
        for form in run.identification.forms:
            tau_hat = run.identification.predict(run.matrix, sig.dq, form)[:, j]
            ax.plot(*decimated(sig.time, tau_hat), lw=0.7, label=f"τ̂ {form}")
        if held is not None:
            t = sig.time[held.mask]
            ax.axvspan(float(t[0]), float(t[-1]), color="tab:orange", alpha=0.08)
        ax.set_ylabel(joint, fontsize=7)
    axes[0][0].legend(fontsize=7, loc="best", ncol=4)
    axes[-1][0].set_xlabel("t (s); held-out part shaded")
    fig.suptitle("Measured and predicted joint torque (filtered alike)")
    fig.tight_layout()
    paths = save_figure(fig, folder, "torques", ("png",))
    fig, axes = plt.subplots(n, 1, figsize=(9, 1.5 * n + 0.6), sharex=True, squeeze=False)
    for j, joint in enumerate(sig.joint_names):
        ax = axes[j][0]
        for form in run.identification.forms:
            tau_hat = run.identification.predict(run.matrix, sig.dq, form)[:, j]
            ax.plot(*decimated(sig.time, sig.tau[:, j] - tau_hat), lw=0.6, label=form)
        if held is not None:
            t = sig.time[held.mask]
            ax.axvspan(float(t[0]), float(t[-1]), color="tab:orange", alpha=0.08)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(joint, fontsize=7)
    axes[0][0].legend(fontsize=7, loc="best", ncol=3)
    axes[-1][0].set_xlabel("t (s); held-out part shaded")
    fig.suptitle("Residual τ − τ̂ per joint (N·m)")
    fig.tight_layout()
    return paths + save_figure(fig, folder, "residuals", ("png",))


def _filter_figure(run: IdentifyRun, folder: OutputFolder) -> list[Path]:
    import matplotlib.pyplot as plt

    from ndob.io.figures import save_figure

    cutoffs = [r.cutoff for r in run.sweep]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for j, joint in enumerate(run.log.joint_names):
        axes[0].plot(cutoffs, [r.own[j] for r in run.sweep], marker="o", label=joint)
        axes[1].plot(cutoffs, [r.on_main[j] for r in run.sweep], marker="o")
    axes[0].set_title("same filter on τ")
    axes[1].set_title(f"on the {run.filter.cutoff:g} Hz signals")
    for ax in axes:
        ax.set_xlabel("cutoff (Hz)")
    axes[0].set_ylabel("RMS residual (N·m)")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, folder, "filter", ("png",))


def write_identify(
    run: IdentifyRun, out: str | Path, prior_name: str, figures: bool = True
) -> list[Path]:
    """Write the files of the module docs into `out`; returns their paths."""
    folder = OutputFolder.create(out)
    ident = run.identification
    written: list[Path] = []
    with folder.lock("identify"):
        tables = {
            "parameters.parquet": parameters_frame(ident),
            "base_parameters.parquet": base_frame(ident),
            "residuals.parquet": residual_frame(run),
            "torques.parquet": torques_frame(run),
        }
        for name, frame in tables.items():
            with folder.atomic(name) as handle:
                frame.to_parquet(handle, index=False)
            written.append(folder.file(name))
        model = identified_model(run.model, ident.theta, ident.layout)  # type: ignore[arg-type]
        layout = ident.layout
        urdf = urdf_text(
            model,
            viscous=ident.theta[layout.group("viscous")],
            coulomb=ident.theta[layout.group("coulomb")],
        )
        written.append(folder.write_text("model.urdf", urdf))
        table = friction_file(run, "model.urdf", prior_name)
        written.append(folder.write_text("friction.toml", friction_text(table)))
        written.append(folder.write_text("report.md", report_text(run)))
        if figures:
            sub = folder.sub("figures")
            written += _torque_figure(run, sub)
            if run.sweep:
                written += _filter_figure(run, sub)
    return written
