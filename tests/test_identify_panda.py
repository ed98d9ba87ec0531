"""The real Panda log (`../shared/data/panda_excitation`, GPL-3.0: read in place, never
copied): identified from the URDF's kinematics alone, the model beats the one Gaz et al.
(RA-L 2019) published on held-out data, every joint. Skipped, saying why, without the data.

Protocol (issue 18): fit on t < 14.61 s, evaluate on t ≥ 14.61 s, q̈ from a 10 Hz
zero-phase filter of q̇, with τ_J, q and q̇ filtered alike.
"""

from __future__ import annotations

import numpy as np
import pytest

from ndob.identify.filtering import FilterSpec
from ndob.identify.fit import IdentifyOptions
from ndob.identify.run import Split, run_identification
from ndob.logs import data_dir
from ndob.models import load

FOLDER = data_dir() / "panda_excitation"
#: Gaz et al.'s published model with friction, RMS residual on t ≥ 14.61 s (issue 18), N·m.
PUBLISHED = np.array([0.36, 0.73, 0.32, 0.47, 0.15, 0.14, 0.07])

pytestmark = pytest.mark.skipif(
    not FOLDER.is_dir(), reason=f"the Panda log is not at {FOLDER} (set NDOB_DATA_DIR)"
)


@pytest.fixture(scope="module", params=[0.0, None], ids=["no trim", "trim 3/cutoff"])
def run(request):
    from ndob.logs import load_panda_excitation

    log = load_panda_excitation(FOLDER, time_base="ticks")
    options = IdentifyOptions(forms=("viscous_coulomb", "stribeck", "sigmoid"))
    return run_identification(
        log,
        load("panda"),
        Split(at=14.61, fit="before", reverse=True),
        FilterSpec(10.0, trim=request.param),
        options,
    )


def test_beats_the_published_model_on_every_joint(run):
    for form in run.identification.forms:
        held = run.main.residual[(form, "held-out")]
        assert np.all(held < PUBLISHED), (form, held)


def test_both_ways_round_below_the_urdf(run):
    """Fitted on the last 30 % (under half a period of the excitation) and evaluated on the
    first 70 %, every form still explains far more than the bundled URDF does."""
    assert run.reverse is not None
    for form in run.reverse.identification.forms:
        held = run.reverse.residual[(form, "held-out")]
        assert np.all(held < 0.35 * run.prior_residual["fit"]), (form, held)


def test_the_identified_panda_is_consistent_and_absorbs_the_missing_hand(run):
    ident = run.identification
    assert ident.consistent.min_eigenvalues.min() > -1e-8
    assert ident.check.condition < 100 and not ident.check.unseen
    # link-side torque sensors: no rotor inertia reaches τ_J
    assert np.all(ident.theta[ident.layout.group("armature")] < 1e-3)
    # the log was recorded without the hand: the torques see less first moment on link 7's
    # axis than the URDF (hand included) declares
    link7 = ident.layout.body(6)
    assert abs(ident.theta[link7][3]) < abs(ident.prior[link7][3])
