"""Each physical step starts from the extrapolated state 2 U^n - U^(n-1) (`extrapolate = 1`, the
default; docs/solver.md "Start each step from the extrapolated state"). The limiter is frozen after
`limiter_freeze_inner` inner iterations, at a state that depends on where the step started: from
U^n it is frozen about a whole step away from the step's solution, and the converged step keeps
that error. Real solver runs on the thin plate, tiny mesh, pitching 16 steps per cycle, 2 cycles
of which the first is the transient; the reference is the step solved with the limiter never
frozen (`limiter_freeze_inner = 0`), which on this case converges to 1e-5 every step, so it is the
BDF2 solution of the limited scheme itself, whatever the start."""
from __future__ import annotations

import re

import pytest

from conftest import spec_with_settings
from fosc.case import run_case
from fosc.fit import fit_case
from fosc.history import read_history
from fosc.spec import apply_overrides

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("solver_available")]


def pitch(study, **settings):
    # the residual criterion alone (inner_force_tol = 0): these tests pin where it stops the steps
    spec = apply_overrides(spec_with_settings("plate", inner_max_iter=300, inner_force_tol=0.0, **settings), level="tiny", cycles=2,
                           steps_per_cycle=16, transient_cycles=1, periodic_tol=0.0, threads=1)
    h = read_history(run_case(spec, "pitch", 0.0, study).history)
    return h, fit_case(h).coefficients


def test_extrapolated_start_freezes_the_limiter_near_the_step_solution(tmp_path):
    """At the same inner_tol (1e-3, relative to the step's residual at U^n in both runs), the
    default extrapolated start lands within 0.25 % of the never-frozen solution in the damping
    sum, the start from U^n clearly further. The extrapolated steps stop at a drop of their own
    first residual above inner_tol: the tolerance is relative to the residual at U^n, which is
    larger. Measured at the commit: never frozen -0.30665; extrapolated -0.30610 (-0.18 %, 985
    inner iterations); from U^n -0.30561 (-0.34 %, 1104). Cm_alpha, which the freeze hardly
    touches, agrees to 0.02 % in both."""
    # from U^n, so that res_initial is the residual inner_tol is relative to (never frozen, the start
    # does not matter: -0.306649 from U^n, -0.306650 extrapolated)
    ref_h, ref = pitch(tmp_path / "never_frozen", limiter_freeze_inner=0, inner_tol=1e-5, inner_tol_transient=0.0,
                       extrapolate=0)
    d = ref_h.data
    assert (d["res_final"] <= 1.01e-5 * d["res_initial"]).all()  # the reference is converged, every step
    new_h, new = pitch(tmp_path / "extrapolated")  # the defaults
    old_h, old = pitch(tmp_path / "from_Un", extrapolate=0)
    err_new = abs(new["damping_sum"] / ref["damping_sum"] - 1)
    err_old = abs(old["damping_sum"] / ref["damping_sum"] - 1)
    assert err_new < 2.5e-3, f"extrapolated start: damping sum {err_new:.2%} off the never-frozen solution"
    assert err_old > 1.5 * err_new, f"from U^n {err_old:.2%}, extrapolated {err_new:.2%}"
    for c in (new, old):
        assert c["Cm_alpha"] == pytest.approx(ref["Cm_alpha"], rel=2e-4)
    fitted = new_h.data.iloc[16:]
    drop = fitted["res_final"] / fitted["res_initial"]
    assert (drop > 1e-3).sum() >= 4, "the extrapolated steps should stop relative to the (larger) residual at U^n"
    # not from the transient's loose steps: steps whose U^n or U^(n-1) was converged only to
    # inner_tol_transient start from U^n, so they are the U^n run's bit for bit; the first step from
    # two tight steps is extrapolated (its first residual is smaller)
    cfg = (tmp_path / "extrapolated" / "cases" / "pitch_a0" / "solver.cfg").read_text()
    loose = int(re.search(r"^inner_transient_steps = (\d+)$", cfg, re.M).group(1))
    assert loose > 0
    a, b = new_h.data.iloc[: loose + 2], old_h.data.iloc[: loose + 2]
    assert (a["res_initial"].to_numpy() == b["res_initial"].to_numpy()).all()
    assert (a["Cm"].to_numpy() == b["Cm"].to_numpy()).all()
    first = loose + 2  # 0-based row of step loose + 3
    assert new_h.data["res_initial"].iloc[first] < 0.5 * old_h.data["res_initial"].iloc[first]
