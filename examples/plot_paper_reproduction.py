"""
The paper's SCARA study and its sign erratum
============================================

Mohammadi, Marquez and Tavakoli track a square wave with a 4-joint SCARA under Stribeck
friction and a payload that drops from 10 N to 5 N at 7 s, with computed torque alone and
with their disturbance observer. This example runs the bundled scenario of that study
(``paper_scara``), draws the paper's Fig. 2 and Fig. 3, checks the gains against
Theorem 1, and shows what the sign erratum of eqs. (10)–(11) changes: with the coupling
term's sign as printed, the loop is unstable.

Runs in about 6 s once its loops are compiled; the first run compiles them, about 40 s.
"""

# %%
# The study as a scenario file
# ----------------------------
# The scenario ships with ndob (``ndob run scenarios/paper_scara.toml`` runs it from the
# command line). It holds three cases: computed torque alone (``ctc``), with the paper's
# observer (``dob``), and with the observer's coupling term signed as printed in eq. (11)
# (``dob_printed_sign``).

import warnings

import matplotlib.pyplot as plt
import numpy as np

from ndob.analysis import compute_metrics
from ndob.analysis.erratum import one_joint_spectral_abscissa
from ndob.controllers import check_theorem1
from ndob.io.figures import disturbance_figure, joint_positions_figure
from ndob.scenario import bundled_scenario, load_scenario, run_case

scenario = load_scenario(bundled_scenario("paper_scara"))
for name, case in scenario.cases.items():
    print(f"{name:18s} {case.label}")

results = {name: run_case(scenario, name) for name in scenario.cases}
print("compiled:", all(r.metadata["path"] == "compiled" for r in results.values()))

# %%
# Fig. 2: joint positions
# -----------------------
# Without the observer, the payload's weight holds joint 3 (the vertical one) off its
# plateaus and friction stops joint 4 short of them; with it, every joint reaches the
# reference.

fig = joint_positions_figure(
    {"ctc": results["ctc"], "dob": results["dob"]},
    labels={"ctc": "computed torque", "dob": "with the paper's observer"},
)
fig.suptitle("Paper SCARA: reference and joint positions (paper's Fig. 2)")

# %%
# The steady-state error at the end of each plateau, joint by joint (rad, rad, m, rad):

ctc, dob = compute_metrics(results["ctc"]), compute_metrics(results["dob"])
for j, joint in enumerate(results["dob"].joint_names):
    ratio = ctc.steady_state_error[j] / dob.steady_state_error[j]
    print(
        f"{joint}: without {ctc.steady_state_error[j]:.2e}, with {dob.steady_state_error[j]:.2e}"
        f"  (without / with: {ratio:.3g})"
    )

# %%
# Fig. 3: the disturbance and its estimate
# ----------------------------------------
# The observer's estimate τ̂_d against the true lumped disturbance τ_d (friction plus the
# payload's weight through Jᵀ). Its bandwidth on joint j is about α/M_jj: with α = 10 it
# follows the payload on joint 3 (M_33 = 6 kg) and the switch at 7 s, but lags friction's
# steps by seconds on joint 1 (M_11 ≈ 12 kg·m²), and on the light joint 4
# (0.06 kg·m²) it follows the friction and filters out the stick–slip chatter.

fig = disturbance_figure(
    results["dob"], title="Paper SCARA: true disturbance and the observer's estimate (Fig. 3)"
)

# %%
# Theorem 1
# ---------
# The paper's gains (K_p = 16, K_v = 6, α = γ = 10) do not meet its own Theorem 1
# (K_v > γI, and the Lyapunov function's K_p + γK_v − γ²I > 0): ndob warns, but the
# conditions are sufficient only, and the loop above converged anyway.

with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    report = check_theorem1(16.0, 6.0, 10.0, 10.0, n_joints=4)
print("all conditions hold:", report.all_hold)
for failure in report.failures():
    print(" -", failure)
print("warned:", [w.category.__name__ for w in caught])

# %%
# The sign erratum
# ----------------
# From eqs. (1) and (9) the error obeys Δq̈ + K_vΔq̇ + K_pΔq = −M⁻¹Δτ_d; the paper prints
# +M⁻¹Δτ_d in (10). With the right sign, the proof's cross terms cancel only if the
# observer's coupling term enters (11) with a minus sign. ndob uses that sign by default
# (``coupling_sign="corrected"``); ``"printed"`` keeps the equation as published.
#
# On one joint of inertia m the closed loop is linear, so its eigenvalues say which sign
# is stable. For m = 0.06 kg·m² (the size of the SCARA's last joint) and the paper's
# K_p, α and γ:

kv_values = np.linspace(2.0, 20.0, 181)
inertia = 0.06
abscissa = {
    printed: [
        one_joint_spectral_abscissa(inertia, 16.0, kv, 10.0, 10.0, printed) for kv in kv_values
    ]
    for printed in (False, True)
}
print(
    "K_v = 6: max Re(eigenvalue) printed "
    f"{one_joint_spectral_abscissa(inertia, 16.0, 6.0, 10.0, 10.0, True):+.3f} 1/s, corrected "
    f"{one_joint_spectral_abscissa(inertia, 16.0, 6.0, 10.0, 10.0, False):+.3f} 1/s"
)

# %%
# and the full SCARA run of the printed sign, against the corrected one:

fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
left.plot(kv_values, abscissa[False], label="corrected sign (ndob's default)")
left.plot(kv_values, abscissa[True], ls="--", label="sign as printed in (11)")
left.axhline(0.0, color="black", lw=0.8)
left.axvline(6.0, color="grey", lw=0.8, ls=":", label="the paper's $K_v = 6$")
left.set_xlabel("$K_v$ [1/s]")
left.set_ylabel("largest real part of the eigenvalues [1/s]")
left.set_title(f"One joint, m = {inertia} kg·m², $K_p$ = 16, α = γ = 10")
left.legend(fontsize=8)
left.grid(alpha=0.3)

printed, corrected = results["dob_printed_sign"], results["dob"]
j = 3  # joint 4, the lightest: where the printed sign shows first
after = corrected.t >= 5.0  # q(0) = q_d(0): the first error comes with the first switch
right.semilogy(
    corrected.t[after], np.abs(corrected.position_error[after, j]), label="corrected sign"
)
right.semilogy(
    printed.t[after], np.abs(printed.position_error[after, j]), ls="--", label="printed sign"
)
right.set_xlabel("time [s]")
right.set_ylabel(f"|Δq| of {corrected.joint_names[j]} [rad]")
right.set_title("Paper SCARA, joint 4: tracking error")
right.legend(fontsize=8)
right.grid(alpha=0.3, which="both")
fig.suptitle("The sign erratum of eqs. (10)-(11)")
fig.tight_layout()

last = (corrected.t > 18.0) & (corrected.t < 19.99)  # the plateau before the switch at 20 s
print(
    f"joint 4, largest |Δq| over 18-20 s: corrected "
    f"{np.abs(corrected.position_error[last, j]).max():.3g} rad, printed "
    f"{np.abs(printed.position_error[last, j]).max():.3g} rad"
)
plt.show()
