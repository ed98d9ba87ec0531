"""An identification run as tables: pandas frames for Parquet, and the friction table.

- `parameters_frame`: every standard parameter: name, unit, prior (the URDF), the
  least-squares fit completed toward the prior, the consistent (identified) value;
- `base_frame`: every base parameter: its leading standard parameter, its expression,
  the WLS estimate with its standard error, and the consistent model's value;
- `residual_frame`: RMS residual per fit (main, reverse), window, form and joint, with the
  prior model's and the measured torque's RMS;
- `torques_frame`: t, window, measured (filtered) τ and each form's τ̂ per joint;
- `friction_file`: the `friction.toml` content (`ndob.identify.tables`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ndob.identify.fit import Identification
from ndob.identify.friction import FORM_PARAMETERS
from ndob.identify.run import IdentifyRun
from ndob.identify.tables import FrictionFile, FrictionTable


def parameters_frame(ident: Identification) -> pd.DataFrame:
    """One row per parameter of the layout: unit, prior, completed least squares, identified
    value and the scale the fit used."""
    layout = ident.layout
    return pd.DataFrame(
        {
            "parameter": list(layout.names),
            "unit": list(layout.units),
            "prior": ident.prior,
            "least_squares_completed": ident.unconstrained,
            "identified": ident.theta,
            "scale": ident.scales,
        }
    )


def base_frame(ident: Identification) -> pd.DataFrame:
    """One row per base parameter: its leading parameter and expression, whether the log
    excites it, the least-squares estimate with its standard error (also inflated by the
    residual's correlation time), the identified and the prior value."""
    base = ident.base
    estimate = np.full(base.rank, np.nan)
    error = np.full(base.rank, np.nan)
    estimate[list(ident.seen)] = ident.wls.estimate
    error[list(ident.seen)] = ident.wls.std_error
    return pd.DataFrame(
        {
            "base": np.arange(base.rank),
            "leading": list(base.names),
            "expression": [base.expression(k) for k in range(base.rank)],
            "seen_by_log": [k in ident.seen for k in range(base.rank)],
            "least_squares": estimate,
            "std_error": error,
            "std_error_correlated": error * np.sqrt(max(ident.wls.correlation_time, 1.0)),
            "identified": base.of(ident.theta),
            "prior": base.of(ident.prior),
        }
    )


def residual_frame(run: IdentifyRun) -> pd.DataFrame:
    """The RMS torque residual per joint (N·m), long form: fit (main or reverse), part (fit
    or held-out), window, model (each friction form, the prior model, the measured torque
    itself), joint."""
    rows = []
    names = run.log.joint_names
    fits = [("main", run.main)] + ([("reverse", run.reverse)] if run.reverse else [])
    for label, ev in fits:
        windows = {"fit": ev.fit, "held-out": ev.held}
        for (form, part), values in ev.residual.items():
            window = windows[part]
            for j, joint in enumerate(names):
                rows.append((label, part, window.label if window else "", form, joint, values[j]))
    for part, values in run.prior_residual.items():
        for j, joint in enumerate(names):
            rows.append(("main", part, "", "prior model", joint, values[j]))
    for part, values in run.measured_rms.items():
        for j, joint in enumerate(names):
            rows.append(("main", part, "", "measured torque", joint, values[j]))
    return pd.DataFrame(rows, columns=["fit", "part", "window", "model", "joint", "rms"])


def torques_frame(run: IdentifyRun) -> pd.DataFrame:
    """Time series of the fit: t, the part each sample belongs to (fit or held-out), the
    measured torque and each friction form's predicted torque per joint."""
    ident = run.identification
    sig = run.signals
    frame: dict[str, object] = {"t": sig.time}
    part = np.where(run.main.fit.mask, "fit", "held-out")
    frame["part"] = part
    for j, joint in enumerate(sig.joint_names):
        frame[f"tau_measured.{joint}"] = sig.tau[:, j]
    for form in ident.forms:
        tau_hat = ident.predict(run.matrix, sig.dq, form)
        for j, joint in enumerate(sig.joint_names):
            frame[f"tau_predicted.{form}.{joint}"] = tau_hat[:, j]
    return pd.DataFrame(frame)


def friction_file(run: IdentifyRun, urdf_name: str, prior_name: str) -> FrictionFile:
    """The friction table of the main fit (`ndob.identify.tables` module docs)."""
    ident = run.identification
    layout = ident.layout
    theta = ident.theta
    eps = ident.options.coulomb_epsilon
    tables = {
        "viscous_coulomb": FrictionTable(
            "viscous_coulomb",
            {
                "viscous": tuple(theta[layout.group("viscous")]),
                "coulomb": tuple(theta[layout.group("coulomb")]),
            },
            tuple(theta[layout.group("offset")]),
            eps,
        )
    }
    for form, joints in ident.friction.items():
        names = FORM_PARAMETERS[form]
        params = {k: tuple(float(j.params[i]) for j in joints) for i, k in enumerate(names)}
        tables[form] = FrictionTable(
            form, params, tuple(j.offset for j in joints), 0.0 if form == "sigmoid" else eps
        )
    model = run.model
    gravity = np.array(model.pin_model.gravity.linear, dtype=np.float64)  # type: ignore[attr-defined]
    fit = run.main.fit.label
    return FrictionFile(
        joint_names=layout.joint_names,
        armature=tuple(theta[layout.group("armature")]),
        tables=tables,
        gravity=(float(gravity[0]), float(gravity[1]), float(gravity[2])),
        tool_frame=model.tool_frame,  # type: ignore[attr-defined]
        urdf=urdf_name,
        prior_model=prior_name,
        fitted=f"{fit} of {run.log.source} (time base {run.log.time_base}); "
        f"{run.filter.describe()}",
    )
