"""The steady start's Newton stage (`steady_solver = newton`): LU-SGS from the free stream, then,
once the second-order residual has dropped by `newton_switch_drop` or stalled, the limiter frozen
and Newton-GMRES (docs/solver.md, "Steady start: LU-SGS, then Newton-GMRES"). Thin plate, tiny
mesh (1990 cells): a real solver run each, ~1 s."""
from __future__ import annotations

import re
import subprocess

import pandas as pd
import pytest

from conftest import real_job
from fosc.solver_adapters import get_adapter
from fosc.solver_adapters.bundled import solver_binary

pytestmark = pytest.mark.usefixtures("solver_available")

# the residual criterion alone (no force-settling stop), far below the 1e-6 default
TO_RESIDUAL = {"steady_tol": 1e-8, "steady_max_iter": 600, "steady_force_tol": 0.0}


def _steady(tmp_path, mesh_cache, name, **settings):
    _, job = real_job("plate", "steady", 2.0, tmp_path / name, mesh_cache, level="tiny")
    job.solver_settings = {**job.solver_settings, **TO_RESIDUAL, **settings}
    raw = get_adapter("bundled").run(job)
    return job, raw, (job.case_dir / "solver.log").read_text()


def test_newton_stage_reaches_the_residual_criterion_in_fewer_iterations_at_the_same_steady_state(tmp_path, mesh_cache):
    """Measured at the commit: LU-SGS 174 iterations to 1e-8, the Newton stage from iteration 92
    (residual 9.9e-3 of the first) 99. The limiter is frozen at the same iteration on both paths
    (the two runs are identical up to the switch), so both converge to one discrete steady state:
    forces equal within 1e-6 relative (both residuals are below 1e-8 of the first)."""
    _, lu, lu_log = _steady(tmp_path, mesh_cache, "lusgs", steady_solver="lusgs")
    _, nk, nk_log = _steady(tmp_path, mesh_cache, "newton", steady_solver="newton")
    assert lu.attrs["steady_status"] == "converged" and nk.attrs["steady_status"] == "converged"
    assert "Newton-GMRES from here (residual dropped by newton_switch_drop" in nk_log
    assert "Newton-GMRES" not in lu_log
    n_lu, n_nk = int(lu.attrs["steady_iterations"]), int(nk.attrs["steady_iterations"])
    assert n_nk < 0.7 * n_lu, (n_nk, n_lu)
    for c in ("CN", "Cm"):
        a, b = lu.data[c].iloc[-1], nk.data[c].iloc[-1]
        assert abs(a - b) <= 1e-6 * abs(a), (c, a, b)
    # the switch is where the second-order residual first fell to newton_switch_drop (1e-2) of the first
    h = pd.read_csv(tmp_path / "newton" / "cases" / "steady_a2" / "history.csv")
    switch = int(nk_log.split("Newton-GMRES from here")[0].rsplit("iteration ", 1)[1].split(":")[0])
    assert h.res_final[h.step == switch].item() <= 1e-2 * h.res_final.iloc[0]


def test_a_stalled_residual_switches_to_newton(tmp_path, mesh_cache):
    """With the drop criterion off, the stall test alone triggers the switch; here it is made
    strict (less than a 90 % fall over 10 iterations is a stall) so that it fires on the plate,
    whose LU-SGS start does not chatter. Re-checked from history.csv: stalled at the switch, not
    one iteration earlier."""
    _, raw, log = _steady(tmp_path, mesh_cache, "stall", steady_solver="newton", newton_switch_drop=0.0,
                          steady_stall_window=10, steady_stall_drop=0.9)
    assert "Newton-GMRES from here (residual stalled over steady_stall_window" in log
    assert raw.attrs["steady_status"] == "converged"
    h = pd.read_csv(tmp_path / "stall" / "cases" / "steady_a2" / "history.csv").set_index("step").res_final
    switch = int(log.split("Newton-GMRES from here")[0].rsplit("iteration ", 1)[1].split(":")[0])
    second = int(log.split(": second order from here")[0].rsplit("iteration ", 1)[1])

    def stalled(s):  # the rule of steady_monitor.hpp residual_stalled, window 10 (11 values)
        return s - 10 >= second and min(h[s], h[s - 1]) > 0.1 * min(h[s - 10], h[s - 9])

    assert stalled(switch) and not stalled(switch - 1)


def test_restart_across_the_newton_switch_is_bit_for_bit(tmp_path, mesh_cache):
    """Killed after a checkpoint of the Newton stage (switch at 92, checkpoints every 4, kill on
    the progress line of 100), restarted: the history equals the uninterrupted run's to the last bit. The run goes on
    to its 130 iterations (steady_tol 1e-14 is out of reach), so that the kill lands long before
    its end and the Newton steps after the restart include the round-off end game."""
    settings = {**TO_RESIDUAL, "steady_solver": "newton", "steady_tol": 1e-14, "steady_max_iter": 130,
                "checkpoint_every": 4}
    adapter = get_adapter("bundled")
    _, job = real_job("plate", "steady", 2.0, tmp_path / "a", mesh_cache, level="tiny")
    job.solver_settings = {**job.solver_settings, **settings}
    full = adapter.run(job).data
    full_log = (job.case_dir / "solver.log").read_text()
    assert "Newton-GMRES from here" in full_log

    _, job2 = real_job("plate", "steady", 2.0, tmp_path / "b", mesh_cache, level="tiny")
    job2.solver_settings = dict(job.solver_settings)
    adapter.prepare(job2)
    proc = subprocess.Popen([str(solver_binary()), "solver.cfg"], cwd=job2.case_dir, stdout=subprocess.PIPE, text=True)
    for line in proc.stdout:
        if line.startswith("PROGRESS") and int(line.split()[1]) >= 100:
            proc.kill()
            break
    assert proc.wait() != 0
    adapter.prepare(job2)  # unchanged inputs + checkpoint -> restart = 1
    assert "restart = 1" in (job2.case_dir / "solver.cfg").read_text()
    resumed = adapter.launch(job2).data.drop_duplicates("step", keep="last").reset_index(drop=True)
    # resumed inside the Newton stage (96, or 100 if the kill came late), not before the switch
    log = (job2.case_dir / "solver.log").read_text()
    step = int(re.search(r"restart from checkpoint.bin: phase steady, step (\d+)", log).group(1))
    switch = int(re.search(r"iteration (\d+): Newton-GMRES from here", full_log).group(1))
    assert switch < step < 130, (switch, step)
    cols = ["step", "Cm", "CN", "CA", "res_final"]
    pd.testing.assert_frame_equal(full[cols], resumed[cols], check_exact=True)


# --- the LU-SGS start: a stalled second-order residual freezes the limiter -----------------------
# (steady_solver = lusgs; the stall test is the Newton switch's, steady_monitor.hpp residual_stalled)
STALL = {"steady_solver": "lusgs", "limiter_freeze": 0.0, "steady_stall_window": 10, "steady_stall_drop": 0.9}


def _iteration_of(log: str, text: str) -> int:
    return int(log.split(text)[0].rsplit("iteration ", 1)[1].split(":")[0])


def test_a_stalled_lusgs_start_freezes_the_limiter_where_it_stalls(tmp_path, mesh_cache):
    """Drop criterion off (limiter_freeze = 0) and the stall test made strict (less than a 90 %
    fall over 10 iterations), so that it fires on the plate: the limiter is frozen at the first
    stalled iteration (re-checked from history.csv), once, and the start still converges. Without
    the stall test (steady_stall_drop = 0) the limiter is never frozen."""
    _, raw, log = _steady(tmp_path, mesh_cache, "stall", **STALL)
    assert log.count("limiter frozen") == 1 and "limiter frozen (residual stalled over steady_stall_window" in log
    assert "Newton-GMRES" not in log and raw.attrs["steady_status"] == "converged"
    h = pd.read_csv(tmp_path / "stall" / "cases" / "steady_a2" / "history.csv").set_index("step").res_final
    frozen, second = _iteration_of(log, ": limiter frozen"), _iteration_of(log, ": second order from here")

    def stalled(s):  # residual_stalled, window 10 (11 values), second-order rows only
        return s - 10 >= second and min(h[s], h[s - 1]) > 0.1 * min(h[s - 10], h[s - 9])

    assert stalled(frozen) and not any(stalled(s) for s in range(second, frozen))
    _, _, never = _steady(tmp_path, mesh_cache, "never", **{**STALL, "steady_stall_drop": 0.0})
    assert "limiter frozen" not in never


def test_restart_before_the_stall_freeze_is_bit_for_bit(tmp_path, mesh_cache):
    """Killed after a checkpoint between the start of second order and the stall freeze, restarted:
    the stall window is replayed from history.csv, so the limiter is frozen at the same iteration
    and the history equals the uninterrupted run's to the last bit."""
    settings = {**TO_RESIDUAL, **STALL, "steady_tol": 1e-10, "checkpoint_every": 2}
    full, full_log, resumed, log, step = _killed_and_resumed(
        tmp_path, mesh_cache, settings, lambda log: _iteration_of(log, ": limiter frozen") - 2)
    frozen, second = _iteration_of(full_log, ": limiter frozen"), _iteration_of(full_log, ": second order from here")
    assert frozen - second >= 10, (second, frozen)
    assert second < step < frozen, (second, step, frozen)
    assert _iteration_of(log, ": limiter frozen") == frozen
    pd.testing.assert_frame_equal(full[COLS], resumed[COLS], check_exact=True)


COLS = ["step", "Cm", "CN", "CA", "res_final"]


def _killed_and_resumed(tmp_path, mesh_cache, settings, kill_at):
    """The plate's steady start run through, then again killed at iteration kill_at(log of the
    first run) and restarted: (full history, its log, resumed history, its log, restart step)."""
    adapter = get_adapter("bundled")
    _, job = real_job("plate", "steady", 2.0, tmp_path / "a", mesh_cache, level="tiny")
    job.solver_settings = {**job.solver_settings, **settings}
    full = adapter.run(job).data
    full_log = (job.case_dir / "solver.log").read_text()
    at = kill_at(full_log)
    _, job2 = real_job("plate", "steady", 2.0, tmp_path / "b", mesh_cache, level="tiny")
    job2.solver_settings = dict(job.solver_settings)
    adapter.prepare(job2)
    proc = subprocess.Popen([str(solver_binary()), "solver.cfg"], cwd=job2.case_dir, stdout=subprocess.PIPE, text=True)
    for line in proc.stdout:
        if line.startswith("PROGRESS") and int(line.split()[1]) >= at:
            proc.kill()
            break
    assert proc.wait() != 0
    adapter.prepare(job2)
    resumed = adapter.launch(job2).data.drop_duplicates("step", keep="last").reset_index(drop=True)
    log = (job2.case_dir / "solver.log").read_text()
    step = int(re.search(r"restart from checkpoint.bin: phase steady, step (\d+)", log).group(1))
    return full, full_log, resumed, log, step


# --- giving up: no new residual low for steady_giveup_window iterations ends the start as unsteady --
# (steady_monitor.hpp ProgressWatch; a new low is one below (1 - steady_stall_drop) x the lowest so far)
GIVEUP = {**STALL, "steady_giveup_window": 15}


def _gave_up_at(h, second: int, window: int, drop: float) -> int:
    """The first iteration with `window` iterations since the last new low (history.csv)."""
    best, best_it = None, 0
    for s in h.index[h.index >= second]:
        if best is None or h[s] < (1 - drop) * best:
            best, best_it = h[s], s
        if s - best_it >= window:
            return s
    return -1


def test_a_start_without_a_new_residual_low_for_the_window_gives_up_as_unsteady(tmp_path, mesh_cache):
    """The plate converges, but made strict (a new low must be 10x below the last, within 15
    iterations) the give-up test fires: at the first iteration it allows, re-checked from
    history.csv; the start ends there, unsteady, and steady.json says which test ended it."""
    _, raw, log = _steady(tmp_path, mesh_cache, "giveup", **GIVEUP)
    assert raw.attrs["steady_status"] == "unsteady" and raw.attrs["steady_ended"] == "stalled"
    assert "giving up (steady_giveup_window)" in log
    h = pd.read_csv(tmp_path / "giveup" / "cases" / "steady_a2" / "history.csv").set_index("step").res_final
    second = _iteration_of(log, ": second order from here")
    at = _iteration_of(log, ": no new residual low")
    assert at == _gave_up_at(h, second, 15, 0.9) == h.index[-1] == int(raw.attrs["steady_iterations"])
    _, off, _ = _steady(tmp_path, mesh_cache, "off", **{**GIVEUP, "steady_giveup_window": 0})
    assert off.attrs["steady_status"] == "converged" and off.attrs["steady_ended"] == "residual"


def test_restart_before_the_give_up_is_bit_for_bit(tmp_path, mesh_cache):
    """Killed after a checkpoint past the start of second order, restarted: the lowest residual
    and its iteration are replayed from history.csv, so the start gives up at the same iteration
    with the same history."""
    settings = {**TO_RESIDUAL, **GIVEUP, "checkpoint_every": 2}
    full, full_log, resumed, log, step = _killed_and_resumed(
        tmp_path, mesh_cache, settings, lambda log: _iteration_of(log, ": no new residual low") - 3)
    at, second = _iteration_of(full_log, ": no new residual low"), _iteration_of(full_log, ": second order from here")
    assert second < step < at, (second, step, at)
    assert _iteration_of(log, ": no new residual low") == at
    pd.testing.assert_frame_equal(full[COLS], resumed[COLS], check_exact=True)


# --- giving up: a Newton stage whose linear solves keep failing (steady_newton_max_failures) ---------
# one GMRES iteration per Newton step leaves ~0.9-0.95 of the right-hand side on the plate: every
# Newton step "fails" and is replaced by an LU-SGS update
FAILING = {"steady_solver": "newton", "gmres_max_iter": 1, "steady_newton_max_failures": 3}


def _failures(log: str) -> list[int]:
    return [int(m) for m in re.findall(r"iteration (\d+): Newton step failed", log)]


def test_a_newton_stage_whose_linear_solves_keep_failing_gives_up_as_unsteady(tmp_path, mesh_cache):
    """At the third failed Newton step the start ends, unsteady, steady.json naming the test; with
    the test off (0) the same start runs on past three failures and does not end on it."""
    _, raw, log = _steady(tmp_path, mesh_cache, "fail", **FAILING)
    assert raw.attrs["steady_status"] == "unsteady" and raw.attrs["steady_ended"] == "newton_failed"
    assert "3 Newton steps failed: giving up (steady_newton_max_failures)" in log
    fails = _failures(log)
    assert len(fails) == 3 and fails[-1] == int(raw.attrs["steady_iterations"])
    _, off, off_log = _steady(tmp_path, mesh_cache, "off", **{**FAILING, "steady_newton_max_failures": 0})
    assert len(_failures(off_log)) > 3 and off.attrs["steady_ended"] != "newton_failed"


def test_restart_keeps_the_count_of_failed_newton_steps(tmp_path, mesh_cache):
    """Killed after the second failed Newton step and restarted from its checkpoint: the count
    comes back from the checkpoint, so the start gives up at the same iteration as the run
    through (a count restarted at 0 would need three more failures)."""
    settings = {**TO_RESIDUAL, **FAILING, "checkpoint_every": 1}
    full, full_log, resumed, log, step = _killed_and_resumed(
        tmp_path, mesh_cache, settings, lambda log: _failures(log)[1] + 1)
    fails = _failures(full_log)
    assert fails[1] <= step < fails[2], (fails, step)  # the checkpoint after the second failure
    assert _iteration_of(log, " Newton steps failed: giving up") == fails[2]
    pd.testing.assert_frame_equal(full[COLS], resumed[COLS], check_exact=True)
