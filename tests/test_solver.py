"""The bundled solver, verified at small size against exact results (docs/reference.md, "Verification cases").

Full-size versions of the same checks are in `make validate` (benchmarks/validate.py)."""
from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest

from conftest import free_stream_state, real_job
from fosc.solver_adapters import get_adapter
from fosc.solver_adapters.bundled import cell_centroids, read_solution, read_surface, solver_binary

pytestmark = pytest.mark.usefixtures("solver_available")


@pytest.mark.parametrize("mode", ["pitch", "plunge", "flap"])
def test_free_stream_preserved_under_rigid_motion(tmp_path, mesh_cache, mode):
    """docs/reference.md, verification case 3: uniform flow stays uniform to 1e-12 after 100 steps of rigid motion.

    The ANF mesh with every boundary a far field: irregular tetrahedra, real motion
    (5 deg at k = 0.3, so each of the 100 steps moves the mesh noticeably)."""
    spec, job = real_job("smoke", mode, 10.0, tmp_path, mesh_cache, amplitude=5.0, k=0.3,
                         cycles=5, steps_per_cycle=20)
    job.boundary_conditions = {m: "farfield" for m in job.mesh.markers}
    job.solver_settings = {**job.solver_settings, "order": 2, "steady_max_iter": 2, "inner_max_iter": 3}
    raw = get_adapter("bundled").run(job)
    assert len(raw.data) == 100
    state = read_solution(job.case_dir)
    ref = free_stream_state(job)
    scale = np.array([job.flow.rho, job.flow.velocity, job.flow.velocity, job.flow.velocity, job.flow.p])
    err = np.abs(state - ref) / scale
    assert err.max() < 1e-12, f"free stream not preserved: max relative change {err.max():.3e}"


def _run_steps(case_dir, cfg="solver.cfg", kill_at=None):
    """Run the solver binary in a prepared case; optionally kill it once it reports step kill_at."""
    proc = subprocess.Popen([str(solver_binary()), cfg], cwd=case_dir, stdout=subprocess.PIPE, text=True)
    for line in proc.stdout:
        if kill_at is not None and line.startswith("PROGRESS") and int(line.split()[1]) >= kill_at:
            proc.kill()
            break
    return proc.wait()


# Newton-GMRES with the block ILU(0) (not the default): a short steady start, then its inner iterations
NEWTON = {"linear_solver": "gmres", "steady_max_iter": 10, "inner_max_iter": 3, "gmres_restart": 8}


@pytest.mark.parametrize("implicit", [{}, NEWTON], ids=["lusgs", "newton_ilu"])
def test_restart_continues_bit_for_bit(tmp_path, mesh_cache, implicit):
    """A run killed after its checkpoint and restarted gives the same history to the last bit."""
    adapter = get_adapter("bundled")
    _, job = real_job("smoke", "pitch", 5.0, tmp_path / "a", mesh_cache, cycles=2, steps_per_cycle=12)
    # 30 inner iterations per step (~0.1 s): the kill at step 9 lands long before the run's end
    job.solver_settings = {**job.solver_settings, "checkpoint_every": 6, "inner_max_iter": 30, "inner_tol": 1e-12,
                           **implicit}
    full = adapter.run(job).data

    _, job2 = real_job("smoke", "pitch", 5.0, tmp_path / "b", mesh_cache, cycles=2, steps_per_cycle=12)
    job2.solver_settings = dict(job.solver_settings)
    adapter.prepare(job2)
    assert _run_steps(job2.case_dir, kill_at=9) != 0  # killed: steps 7..9 are lost, 6 is checkpointed
    adapter.prepare(job2)  # unchanged inputs + checkpoint -> restart = 1
    assert "restart = 1" in (job2.case_dir / "solver.cfg").read_text()
    resumed = adapter.launch(job2).data.drop_duplicates("step", keep="last").reset_index(drop=True)
    cols = ["step", "time", "Cm", "CN", "CA", "res_final"]
    pd.testing.assert_frame_equal(full[cols], resumed[cols], check_exact=True)


def test_checkpoint_by_wall_time_keeps_a_long_run_resumable_between_step_checkpoints(tmp_path, mesh_cache):
    """checkpoint_seconds: a run whose checkpoint_every never comes round (a RANS medium step takes
    minutes, 50 of them are hours) still checkpoints by the clock; killed, it resumes from a step
    near the kill, bit for bit (here every step: the clock is set below a step's time)."""
    import re

    adapter = get_adapter("bundled")
    settings = {"checkpoint_every": 1000, "checkpoint_seconds": 1e-6, "inner_max_iter": 30, "inner_tol": 1e-12}
    _, job = real_job("smoke", "pitch", 5.0, tmp_path / "a", mesh_cache, cycles=2, steps_per_cycle=12)
    job.solver_settings = {**job.solver_settings, **settings}
    full = adapter.run(job).data

    _, job2 = real_job("smoke", "pitch", 5.0, tmp_path / "b", mesh_cache, cycles=2, steps_per_cycle=12)
    job2.solver_settings = dict(job.solver_settings)
    adapter.prepare(job2)
    assert _run_steps(job2.case_dir, kill_at=9) != 0
    adapter.prepare(job2)
    resumed = adapter.launch(job2).data.drop_duplicates("step", keep="last").reset_index(drop=True)
    step = int(re.search(r"restart from checkpoint.bin: phase unsteady, step (\d+)",
                         (job2.case_dir / "solver.log").read_text()).group(1))
    assert 8 <= step <= 9  # by the clock: checkpoint_every = 1000 alone would restart from the steady start
    cols = ["step", "time", "Cm", "CN", "CA", "res_final"]
    pd.testing.assert_frame_equal(full[cols], resumed[cols], check_exact=True)


@pytest.mark.parametrize("implicit", [{}, NEWTON], ids=["lusgs", "newton_ilu"])
def test_results_independent_of_thread_count(tmp_path, mesh_cache, implicit):
    runs = {}
    for threads in (1, 2):
        _, job = real_job("smoke", "flap", 10.0, tmp_path / f"t{threads}", mesh_cache, cycles=2, steps_per_cycle=8)
        job.threads = threads
        job.solver_settings = {**job.solver_settings, "order": 2, **implicit}
        runs[threads] = get_adapter("bundled").run(job).data
    for col in ("Cm", "CN", "CA", "res_final"):
        a, b = runs[1][col].to_numpy(), runs[2][col].to_numpy()
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15, err_msg=col)


def test_cone_surface_pressure_and_shock_angle_match_taylor_maccoll(tmp_path, mesh_cache):
    """docs/reference.md, verification case 2 at small size: 10-deg cone, M 1.96, Taylor-Maccoll Cp 0.1056 within 2 %,
    shock angle 31.85 deg within 0.5 deg (coarse mesh; medium and fine in `make validate`)."""
    import json
    from pathlib import Path

    from fosc.verification import CONE_M196, cone_shock_angle, cone_surface_cp

    _, job = real_job("cone", "steady", 0.0, tmp_path, mesh_cache, level="coarse")
    get_adapter("bundled").run(job)
    length = json.loads((Path(job.mesh.su2).parent / "mesh.json").read_text())["params"]["length"]
    cp = cone_surface_cp(read_surface(job.case_dir), length)
    shock = cone_shock_angle(cell_centroids(Path(job.mesh.su2)), read_solution(job.case_dir)[:, 4], job.flow.p,
                             job.flow.mach, length)
    assert abs(cp / CONE_M196["surface_cp"] - 1) < 0.02, f"cone Cp {cp:.4f}"
    assert abs(shock - CONE_M196["shock_angle_deg"]) < 0.5, f"shock angle {shock:.2f} deg"


def test_constant_plunge_gives_the_moment_of_the_steady_body_at_the_equivalent_incidence(tmp_path, mesh_cache):
    """docs/reference.md, verification case 4 at small size (plate tiny): within 0.5 % (coarse in `make validate`).

    The steady start of the moving run already sees the plunge's grid velocity, so a few
    physical steps show it is (and stays) the moving body's steady state."""
    from fosc.verification import galilean_check

    rec = galilean_check("plate", "tiny", tmp_path, 0.05, mesh_root=mesh_cache, flow_times=5.0, steps=10,
                         settings={"inner_max_iter": 60, "inner_tol": 1e-5})
    assert abs(rec["relative_difference"]) < 0.005, rec


def test_steady_start_stops_on_settled_forces_and_says_so(tmp_path, mesh_cache):
    """The steady start ends when CN and Cm have settled (spread over steady_force_window iterations
    at most steady_force_tol x max(|CA|, |CN|, |Cm|)) even if the residual criterion is out of reach;
    the status reaches the history attributes. The criterion is re-checked here from history.csv."""
    _, job = real_job("plate", "steady", 2.0, tmp_path, mesh_cache, level="tiny")
    job.solver_settings.update(steady_tol=1e-14, steady_max_iter=600, steady_force_tol=1e-5, steady_force_window=20)
    raw = get_adapter("bundled").run(job)
    assert raw.attrs["steady_status"] == "settled"
    n = int(raw.attrs["steady_iterations"])
    assert n < 600
    h = pd.read_csv(job.case_dir / "history.csv")
    assert len(h) == n
    win = h.iloc[-21:]
    scale = max(abs(h.CA.iloc[-1]), abs(h.CN.iloc[-1]), abs(h.Cm.iloc[-1]))
    assert max(np.ptp(win.CN), np.ptp(win.Cm)) <= 1e-5 * scale
    prev = h.iloc[-22:-1]  # one iteration earlier it had not settled
    assert max(np.ptp(prev.CN), np.ptp(prev.Cm)) > 1e-5 * max(abs(h.CA.iloc[-2]), abs(h.CN.iloc[-2]), abs(h.Cm.iloc[-2]))


def test_first_order_steady_start_stops_on_settled_forces_too(tmp_path, mesh_cache):
    """With order = 1 there is no second-order switch to wait for: the settled-forces stop applies
    from the start (it never fired before, and a first-order run went to steady_max_iter with its
    forces settled long before: ANF coarse alpha 10, force spread 1e-9 after 800 iterations)."""
    _, job = real_job("plate", "steady", 2.0, tmp_path, mesh_cache, level="tiny")
    job.solver_settings.update(order=1, steady_tol=1e-14, steady_max_iter=600, steady_force_tol=1e-5,
                               steady_force_window=20)
    raw = get_adapter("bundled").run(job)
    assert raw.attrs["steady_status"] == "settled"
    assert int(raw.attrs["steady_iterations"]) < 600


def test_steady_start_that_neither_converges_nor_settles_is_reported_unsteady(tmp_path, mesh_cache):
    _, job = real_job("plate", "steady", 2.0, tmp_path, mesh_cache, level="tiny")
    job.solver_settings.update(steady_max_iter=5)
    raw = get_adapter("bundled").run(job)
    assert raw.attrs["steady_status"] == "unsteady"
    assert raw.attrs["steady_iterations"] == 5
    assert "UNSTEADY" in (job.case_dir / "solver.log").read_text()
