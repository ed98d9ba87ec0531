"""The real logs replayed: residual tables per observer and joint, UR10 contacts, figures.

Replays the bundled UR10 logs (MIT) with the bundled `ur10` model and, where
`ndob.logs.data_dir()` has it, the Panda excitation log (GPL-3.0, read in place, never
copied) with the bundled `panda`, every observer tuned at ω = 20 rad/s; prints per joint the
RMS, maximum and 99.9th percentile of |τ̂| (markdown tables for docs/data.md), runs the
bundled example `src/ndob/data/ur10/contacts.toml` (its contacts and thresholds), and the
Panda false alarms per minute (thresholds on the first half, counted on the second). Writes
derived figures only: `docs/figures/ur10_contacts.png`, `docs/figures/ur10_residuals.png`,
`docs/figures/panda_residuals.png`.

    python studies/real_logs.py            # about 2-4 minutes (compiles each observer)
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ndob.analysis.calibration import calibrate
from ndob.logs import bundled_ur10, data_dir, load_panda_excitation, load_ur10_ext_observer
from ndob.logs.replay import replay
from ndob.logs.replay_detect import detect_contacts
from ndob.logs.replay_file import load_replay_file
from ndob.models import load

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "docs" / "figures"
OBSERVERS = ["momentum", "paper", "momentum2", "eso", "acceleration", "kalman", "linear_dob", "tde"]
BANDWIDTH = 20.0


def table(title: str, result, joints) -> None:  # type: ignore[no-untyped-def]
    print(f"\n{title}\n")
    print("| observer | " + " | ".join(f"q{j + 1}" for j in range(len(joints))) + " |")
    print("|---" * (len(joints) + 1) + "|")
    for name in result.observers:
        s = result.summary(name)
        cells = [
            f"{r:.2f} / {m:.1f} / {p:.1f}"
            for r, m, p in zip(s["rms"], s["max"], s["p99.9"], strict=True)
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")


def ur10() -> None:
    model = load("ur10")
    results = {}
    for name in ("link4", "ur-static", "no_torque"):
        log = load_ur10_ext_observer(bundled_ur10(name), time_base="stamps", model=model)
        results[name] = replay(log, model, OBSERVERS, bandwidth=BANDWIDTH)
        table(
            f"UR10 {name}: RMS / max / 99.9th percentile of |τ̂|, N·m",
            results[name],
            model.joint_names,
        )
    spec = load_replay_file(ROOT / "src" / "ndob" / "data" / "ur10" / "contacts.toml")
    main = replay(spec.log, spec.model, spec.observers, bandwidth=spec.bandwidth)
    cal = {
        k: replay(v, spec.model, spec.observers, bandwidth=spec.bandwidth)
        for k, v in spec.calibration.items()
    }
    assert spec.detection is not None
    reports = detect_contacts(spec.detection, main, cal)
    t0 = float(main.t[0])
    for name, rep in reports.items():
        print(
            f"\n{name}: thresholds {np.round(rep.calibration.thresholds, 2)}; false alarms {rep.false_alarms}"
        )
        for c in rep.contacts:
            print(
                f"  contact {c.start - t0:.2f}-{c.end - t0:.2f} s joints {c.joints} peak {c.peak:.2f}"
            )
    # False alarms of those thresholds on the other log without (declared) contacts.
    from ndob.analysis.calibration import false_alarms

    for name, rep in reports.items():
        r = results["no_torque"]
        count, minutes = false_alarms(rep.calibration.detector, r.t, r.tau_hat[name][:, :3])
        print(
            f"{name} on no_torque.csv: {count} alarms in {minutes * 60:.1f} s ({count / minutes:.1f}/min)"
        )

    rep = reports["momentum"]
    fig, axes = plt.subplots(4, 1, figsize=(9, 7.5), sharex=True)
    for ax, j in zip(axes[:3], rep.joints, strict=True):
        theta = rep.calibration.thresholds[j - 1]
        ax.plot(main.t - t0, main.tau_hat["momentum"][:, j - 1], lw=0.8)
        ax.axhline(theta, color="k", ls="--", lw=0.7)
        ax.axhline(-theta, color="k", ls="--", lw=0.7)
        for c in rep.contacts:
            ax.axvspan(c.start - t0, c.end - t0, color="tab:red", alpha=0.25)
        ax.set_ylabel(f"τ̂ {model.joint_names[j - 1]}\n(N·m)", fontsize=7)
    axes[3].plot(main.t - t0, main.dq[:, :3], lw=0.8)
    axes[3].set_ylabel("q̇ joints 1-3\n(rad/s)", fontsize=7)
    axes[3].set_xlabel("t (s)")
    fig.suptitle(
        "UR10 link4.csv: momentum observer τ̂, thresholds from ur-static.csv (dashed), detections"
    )
    fig.tight_layout()
    fig.savefig(FIGURES / "ur10_contacts.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(6, 1, figsize=(9, 9), sharex=False)
    for j, ax in enumerate(axes):
        for name, r in results.items():
            ax.plot(r.t - r.t[0], r.tau_hat["momentum"][:, j], lw=0.7, label=name)
        ax.set_ylabel(model.joint_names[j], fontsize=7)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("t from each log's start (s)")
    fig.suptitle("UR10: momentum observer τ̂ on the three logs (model without friction)")
    fig.tight_layout()
    fig.savefig(FIGURES / "ur10_residuals.png", dpi=90)
    plt.close(fig)


def panda() -> None:
    if not (data_dir() / "panda_excitation").is_dir():
        print(f"\nno Panda log in {data_dir()}: skipped")
        return
    model = load("panda")
    for base in ("stamps", "ticks"):
        log = load_panda_excitation(time_base=base, model=model)
        r = replay(log, model, OBSERVERS, bandwidth=BANDWIDTH)
        table(
            f"Panda, time base {base}: RMS / max / 99.9th percentile of |τ̂|, N·m",
            r,
            model.joint_names,
        )
        half = r.t < r.t[0] + 0.5 * (r.t[-1] - r.t[0])
        for name in OBSERVERS:
            cal = calibrate(r.t[half], r.tau_hat[name][half], quantile=0.999, margin=1.5)
            found = cal.detector.detect(r.t[~half], r.tau_hat[name][~half])
            minutes = (r.t[~half][-1] - r.t[~half][0]) / 60.0
            print(
                f"  {base} {name}: {len(found) / minutes:.1f} false alarms/min on the second half"
            )
        if base == "stamps":
            fig, axes = plt.subplots(7, 1, figsize=(9, 10), sharex=True)
            for j, ax in enumerate(axes):
                ax.plot(r.t - r.t[0], r.tau_hat["momentum"][:, j], lw=0.7, label="momentum")
                ax.plot(r.t - r.t[0], r.tau_hat["paper"][:, j], lw=0.5, alpha=0.7, label="paper")
                ax.set_ylabel(f"τ̂ q{j + 1}", fontsize=7)
            axes[0].legend(fontsize=7, ncol=2)
            axes[-1].set_xlabel("t (s)")
            fig.suptitle(
                "Panda excitation log: τ̂ = the bundled URDF's error (no friction, hand included)"
            )
            fig.tight_layout()
            fig.savefig(FIGURES / "panda_residuals.png", dpi=90)
            plt.close(fig)


if __name__ == "__main__":
    FIGURES.mkdir(parents=True, exist_ok=True)
    ur10()
    panda()
