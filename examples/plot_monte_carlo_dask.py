"""
Monte Carlo on a Dask cluster
=============================

How robust is the paper's observer to what nobody knows exactly: the link masses, the
friction, the payload? The bundled ``scara_montecarlo`` scenario draws them (masses and
friction ±20 %, payload 0–2 × the paper's) and runs computed torque with and without the
observer on every draw. This example starts a two-worker Dask cluster on this machine and
sends the sweep to it, by its address: the same call reaches a real cluster with the
scheduler's address instead (``tcp://host:8786``). Then it draws the distribution of the
tracking metrics.

Runs in about 25 s once its loops are compiled; the first run compiles them, about 190 s.
Starting the cluster takes about 7 s of either.
"""

# %%
# The design
# ----------
# The ``[sweep]`` section of the scenario declares the distributions; sample i draws from
# ``SeedSequence(seed).spawn(N)[i]``, so any sample can be rerun alone with the same
# numbers (``ndob.sweep.rerun_sample``). 80 samples here (the file says 200).

import logging
import tempfile

import matplotlib.pyplot as plt
import numpy as np
from distributed import LocalCluster

from ndob.scenario import bundled_scenario, load_scenario
from ndob.sweep import parse_design, run_sweep

scenario = load_scenario(bundled_scenario("scara_montecarlo"))
SAMPLES = 80

# %%
# Start a cluster and run the sweep on it
# ---------------------------------------
# Dask starts its workers as new Python processes that import this script again, so code
# that starts a cluster must sit under ``if __name__ == "__main__":`` (true when the script
# runs, false in the workers' import). Each worker runs chunks of samples through
# ``ndob.simulate_batch``: compiled, with one thread per worker here.
#
# On a real cluster: ``run_sweep(..., executor="dask", scheduler="tcp://10.0.0.5:8786")``,
# with ndob installed on the workers. Results land in the output folder as Parquet parts
# while chunks finish; rerunning the same call resumes where it stopped.

if __name__ == "__main__":
    design = parse_design(scenario, SAMPLES)
    print("parameters:", ", ".join(p.path for p in design.parameters))
    print("cases:", design.cases, f"{design.n_samples} samples")

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,  # no INFO lines from the scheduler and workers
    )
    print("scheduler at", cluster.scheduler_address)
    with tempfile.TemporaryDirectory() as out:
        table = run_sweep(
            scenario,
            out,
            executor="dask",
            scheduler=cluster.scheduler_address,
            samples=SAMPLES,
            quiet=True,
        )
    cluster.close()
    print(len(table), "rows;", int(table["diverged"].sum()), "diverged")

# %%
# The distribution of the metrics
# -------------------------------
# One row per (sample, case). Steady-state error at the end of each plateau, per joint,
# with and without the observer:

if __name__ == "__main__":
    ctc = table[table["case"] == "ctc"].set_index("sample")
    dob = table[table["case"] == "dob"].set_index("sample")
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5))
    for j, ax in enumerate(axes.flat):
        column = f"steady_state_error_q{j + 1}"
        unit = "m" if j == 2 else "rad"
        values = np.concatenate((ctc[column], dob[column]))
        bins = np.geomspace(values.min(), values.max(), 30)
        ax.hist(ctc[column], bins=bins, alpha=0.6, label="computed torque")
        ax.hist(dob[column], bins=bins, alpha=0.6, label="with the paper's observer")
        ax.set_xscale("log")
        ax.set_xlabel(f"steady-state error of q{j + 1} [{unit}]")
        ax.set_ylabel("samples")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"SCARA Monte Carlo, {SAMPLES} samples: masses, friction and payload drawn")
    fig.tight_layout()

    ratio = ctc["steady_state_error_q3"] / dob["steady_state_error_q3"]
    print(
        "q3 steady-state error, without / with the observer: median "
        f"{ratio.median():.0f}x, 5th percentile {ratio.quantile(0.05):.0f}x"
    )

# %%
# Joint 3 (the vertical one) against the payload drawn: computed torque's error spreads
# over a decade at any payload (the link masses drawn move it too); with the observer it
# stays one to three orders of magnitude lower, growing slowly with the weight it carries.

if __name__ == "__main__":
    payload = ctc["disturbance.1.weights:scale"]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(payload, ctc["steady_state_error_q3"], "o", ms=4, label="computed torque")
    ax.semilogy(payload, dob["steady_state_error_q3"], "s", ms=4, label="with the observer")
    ax.set_xlabel("payload weight drawn, × the paper's (10 N, then 5 N)")
    ax.set_ylabel("steady-state error of q3 [m]")
    ax.set_title("SCARA Monte Carlo: joint 3 against the payload (one dot a sample)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    plt.show()
