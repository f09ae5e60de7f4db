"""A physical step's inner iterations also end once its forces have settled (`inner_force_tol`,
solver/src/unsteady.cpp; docs/solver.md "Inner iterations stop on the forces"): real solver runs on
the thin plate, tiny mesh, pitching 16 steps per cycle x 2 cycles."""
from __future__ import annotations

import re

import pytest

from conftest import spec_with_settings
from fosc.case import run_case
from fosc.fit import fit_case
from fosc.history import read_history
from fosc.layout import Study
from fosc.spec import apply_overrides

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("solver_available")]

CAP = 100


def pitch(study, **settings):
    spec = apply_overrides(spec_with_settings("plate", inner_max_iter=CAP, inner_tol=1e-5, **settings), level="tiny",
                           cycles=2, steps_per_cycle=16, transient_cycles=1, periodic_tol=0.0, threads=1)
    out = run_case(spec, "pitch", 0.0, study)
    log = (Study(study).case_dir(out.name) / "solver.log").read_text()
    m = re.search(r"inner iterations: median (\d+); (\d+) steps ended on the residual \(inner_tol\), (\d+) on the "
                  r"forces \(inner_force_tol\), (\d+) at inner_max_iter", log)
    assert m, "solver.log has no inner-iteration summary"
    h = read_history(out.history)
    return h, fit_case(h), [int(x) for x in m.groups()]


def test_steps_end_on_settled_forces_with_the_derivatives_of_the_residual_criterion(tmp_path):
    """inner_tol 1e-5: the residual-only run takes 18-61 inner iterations per step, none at the cap.
    With inner_force_tol 1e-5 more than half the steps end on the forces (solver.log's count), the
    run takes fewer inner iterations, and the fitted derivatives agree with the residual-only run's
    to 0.1 %. Measured at the commit: 1030 against 1394 inner iterations, 20 of 32 steps ended on
    the forces, damping sum -0.306503 against -0.306531 (0.01 %); at 1e-4 it is 0.16 % off."""
    ref_h, ref, (_, ref_res, ref_forces, ref_cap) = pitch(tmp_path / "residual", inner_force_tol=0.0)
    h, fit, (median, n_res, n_forces, n_cap) = pitch(tmp_path / "forces", inner_force_tol=1e-5)
    assert ref_forces == 0 and ref_res + ref_cap == len(ref_h.data)
    assert n_res + n_forces + n_cap == len(h.data)
    assert n_forces > len(h.data) // 2
    assert h.data["inner_iters"].sum() < 0.8 * ref_h.data["inner_iters"].sum()
    for name in ("Cm_alpha", "damping_sum"):
        assert fit.coefficients[name] == pytest.approx(ref.coefficients[name], rel=1e-3), name
