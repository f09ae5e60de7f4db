"""The transient cycles, which the fit drops, stop their inner iterations at the looser
`inner_tol_transient` (solver/src/unsteady.cpp; docs/solver.md "The transient cycle
costs less"): real solver runs on the thin plate, tiny mesh, pitching 16 steps per cycle, 2 cycles of
which the first is the transient."""
from __future__ import annotations

import pytest

from conftest import spec_with_settings
from fosc.case import run_case
from fosc.fit import fit_case
from fosc.history import read_history
from fosc.spec import apply_overrides

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("solver_available")]

STEPS = 16
LOOSE = STEPS - STEPS // 4  # the transient steps at inner_tol_transient (fosc.case.make_job)


def pitch(study, **settings):
    # from U^n (extrapolate = 0): then the history's res_initial is the residual the tolerances are
    # relative to (from the extrapolated start they are relative to the larger residual at U^n)
    # the residual criterion alone (inner_force_tol = 0): the test pins where it stops the steps
    spec = apply_overrides(spec_with_settings("plate", inner_max_iter=100, extrapolate=0, inner_force_tol=0.0,
                                              **settings), level="tiny", cycles=2,
                           steps_per_cycle=STEPS, transient_cycles=1, periodic_tol=0.0, threads=1)
    h = read_history(run_case(spec, "pitch", 0.0, study).history)
    return h, fit_case(h)


def test_transient_cycle_but_its_last_quarter_stops_at_inner_tol_transient(tmp_path):
    """The first 12 of the 16 transient steps stop at their first inner iteration below 0.03 of the
    step's first residual, the last 4 and the fitted cycle below 1e-3 (re-checked from the
    history's drops); the transient cycle takes far fewer inner iterations, and the fitted
    derivatives equal those of the run with every step at inner_tol (inner_tol_transient = 0)
    to 1e-4: the state the fitted cycle starts from is converged as tightly. Measured at the
    commit: 424 against 685 inner iterations in the transient cycle, damping sum -0.30561 both."""
    loose, fit_loose = pitch(tmp_path / "loose", inner_tol_transient=0.03, inner_tol=1e-3)
    tight, fit_tight = pitch(tmp_path / "tight", inner_tol_transient=0.0, inner_tol=1e-3)
    d = loose.data
    drop = (d["res_final"] / d["res_initial"]).to_numpy()
    assert (drop[:LOOSE] <= 0.03).all() and (drop[LOOSE:] <= 1e-3).all()
    assert (drop[:LOOSE] > 1e-3).all()  # stopped at the looser tolerance, each of them
    assert d["inner_iters"].iloc[:STEPS].sum() < 0.7 * tight.data["inner_iters"].iloc[:STEPS].sum()
    for name in ("Cm_alpha", "damping_sum"):
        assert fit_loose.coefficients[name] == pytest.approx(fit_tight.coefficients[name], rel=1e-4), name
