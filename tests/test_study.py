"""The study workflow (fosc.case, fosc.sweep, fosc.layout): the study directory, run_case and run_sweep, with the real
bundled solver on the real gmsh mesh of the smoke spec (ANF, tiny level, 2 cycles x 12 steps).

Failures are genuine: a divergence comes from an unstable LU-SGS setting (lusgs_omega well below
1 with a huge CFL), not from a stand-in program."""
from __future__ import annotations

import json
import math
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import seed_study_mesh, spec_with_settings
from fosc import case as fcase
from fosc.cli.common import parse_list
from fosc.errors import FoscError, SolverError
from fosc.layout import Study, results_dir_of
from fosc.motion import Kinematics, time_levels
from fosc.names import case_name
from fosc.spec import load_spec
from fosc.sweep import run_sweep

pytestmark = pytest.mark.usefixtures("solver_available")

N_STEPS = 2 * 12  # smoke spec: cycles x steps_per_cycle
#: the steady phase is stable (CFL 1..2) but the dual-time inner iterations are not: LU-SGS with
#: omega = 0.05 and CFL 1e4 has almost no diagonal, so the first physical step blows up
UNSTABLE_INNER = dict(lusgs_omega=0.05, cfl_min=1.0, cfl_max=2.0, cfl_inner=1e4)
#: unstable from the first pseudo-time iterations: a steady solve diverges after a few of them
UNSTABLE_STEADY = dict(lusgs_omega=0.1, cfl_min=10.0, cfl_max=10.0)


@pytest.fixture()
def smoke():
    return load_spec("smoke")


REPO = Path(__file__).resolve().parents[1]


def git_head() -> str:
    """This checkout's commit ("" in an unpacked source tree)."""
    out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else ""


@pytest.fixture(scope="module")
def pitch10(tmp_path_factory, anf_tiny_mesh, solver_available):
    """One real pitch case at alpha 10 deg, shared by the read-only checks below."""
    root = tmp_path_factory.mktemp("pitch10") / "st"
    out = fcase.run_case(load_spec("smoke"), "pitch", 10.0, root, mesh=anf_tiny_mesh)
    return root, out


def solver_version() -> str:
    from fosc.solver_adapters.bundled import BundledAdapter

    return BundledAdapter().available()[1]


def assert_built_from_this_repository(version: str) -> None:
    """solver_version names the commit the binary was built from (solver/CMakeLists.txt): one of
    this checkout's history, so a result says which code made it ("+changes": built from solver
    sources that differed from that commit)."""
    m = re.fullmatch(r"fosc-solver \S+ \(commit ([0-9a-f]{10})(\+changes)?\)", version)
    assert m, f"no build commit in {version!r}"
    if not git_head():  # an unpacked source tree: no history to check the commit against
        return
    ancestor = subprocess.run(["git", "-C", str(REPO), "merge-base", "--is-ancestor", m.group(1), "HEAD"])
    assert ancestor.returncode == 0, f"the solver was built from {m.group(1)}, not from this checkout's history"


def expected_kinematics(spec, mode: str, alpha0_deg: float):
    flow = spec.flow_state()
    omega = spec.omega
    kin = Kinematics.for_mode(mode, math.radians(alpha0_deg), math.radians(spec.motion.amplitude_deg),
                              omega, flow.velocity)
    return kin, time_levels(omega, spec.motion.cycles, spec.motion.steps_per_cycle)[1:]


def test_case_names():
    assert case_name("pitch", 45) == "pitch_a45"
    assert case_name("steady", -5.0) == "steady_a-5"
    assert case_name("plunge", 7.5) == "plunge_a7.5"


def test_study_layout(tmp_path):
    s = Study(tmp_path / "st")
    assert s.history_path("pitch_a0") == tmp_path / "st" / "results" / "pitch_a0.h5"
    assert s.case_dir("pitch_a0") == tmp_path / "st" / "cases" / "pitch_a0"
    assert s.contains(s.history_path("x")) and not s.contains(tmp_path / "elsewhere")
    assert not (tmp_path / "st").exists()  # a Study object writes nothing


def test_parse_list():
    assert parse_list("0,10, 20") == [0.0, 10.0, 20.0]
    assert parse_list("0:20:10") == [0.0, 10.0, 20.0]
    assert parse_list("pitch,flap", str) == ["pitch", "flap"]
    with pytest.raises(FoscError, match="--alphas"):
        parse_list("0,ten")


def test_run_case_writes_history_with_provenance(pitch10, anf_tiny_mesh, smoke):
    from fosc.history import read_history

    root, out = pitch10
    assert out.status == "done" and out.history == root / "results" / "pitch_a10.h5"
    assert out.n_rows == N_STEPS
    h = read_history(out.history)
    assert h.complete and h.attrs["status"] == "complete"
    for key in ("case", "mode", "alpha0", "amplitude", "omega", "frequency_hz", "reduced_frequency",
                "velocity", "reference_length", "reference_area", "moment_reference", "cycles",
                "steps_per_cycle", "transient_cycles", "solver", "solver_version", "fosc_version",
                "fosc_commit", "mesh_hash", "case_spec", "started", "finished", "source"):
        assert key in h.attrs, key
    assert h.attrs["solver"] == "bundled" and h.attrs["source"] == "solver"
    assert h.attrs["solver_version"] == solver_version() and h.attrs["solver_version"].startswith("fosc-solver")
    assert h.attrs["mesh_hash"] == anf_tiny_mesh.hash
    assert_built_from_this_repository(h.attrs["solver_version"])
    assert h.attrs["fosc_commit"].split("+")[0] == (git_head() or "unknown")  # the code that wrote it
    assert h.attrs["alpha0"] == pytest.approx(math.radians(10.0))
    assert h.attrs["omega"] == pytest.approx(smoke.omega)
    assert json.loads(h.attrs["case_spec"])["motion"]["alpha_deg"] == 10.0
    assert h.attrs["started"] <= h.attrs["finished"]
    assert len(h.data) == N_STEPS

    # the motion columns are those of fosc.motion at the solver's time levels ...
    kin, times = expected_kinematics(smoke, "pitch", 10.0)
    t = h.data["time"].to_numpy()
    np.testing.assert_allclose(t, times, rtol=1e-12)
    sig = kin.signals(times)
    for col in ("theta", "alpha", "theta_dot", "alpha_dot", "q", "h", "h_dot"):
        np.testing.assert_allclose(h.data[col], sig[col], rtol=1e-12, atol=1e-15, err_msg=col)
    A, w = math.radians(1.0), h.attrs["omega"]  # ... which for pitch are these closed forms
    np.testing.assert_allclose(h.data["theta"], A * np.sin(w * t), atol=1e-14)
    np.testing.assert_allclose(h.data["alpha"], math.radians(10) + A * np.sin(w * t), atol=1e-14)
    np.testing.assert_allclose(h.data["q"], A * w * np.cos(w * t), rtol=1e-12, atol=1e-12)

    # ... and the same motion the solver was given (motion.csv, rows 1..N)
    case_dir = root / "cases" / "pitch_a10"
    motion = pd.read_csv(case_dir / "motion.csv")
    assert len(motion) == N_STEPS + 1
    np.testing.assert_allclose(motion["theta"].to_numpy()[1:], h.data["theta"], rtol=1e-15, atol=1e-17)
    # the coefficients are the solver's, unchanged
    raw = pd.read_csv(case_dir / "history.csv")
    for col in ("Cm", "CN", "CA", "res_final", "inner_iters"):
        np.testing.assert_array_equal(h.data[col].to_numpy(), raw[col].to_numpy(), err_msg=col)
    assert np.isfinite(h.data[["Cm", "CN", "CA"]].to_numpy()).all()
    assert h.data["Cm"].std() > 0  # the moment responds to the motion

    case_json = json.loads((case_dir / "case.json").read_text())
    assert case_json["status"] == "complete" and case_json["mesh"]["hash"] == anf_tiny_mesh.hash
    assert case_json["rows"] == N_STEPS and case_json["n_steps"] == N_STEPS
    # everything is inside the study (the mesh came from the shared cache, so no meshes/ here)
    assert {p.name for p in root.iterdir()} <= {"meshes", "cases", "results", "report"}


def test_real_pitch_run_gives_a_stable_static_derivative(tmp_path, anf_tiny_mesh):
    """The ANF about 6.1 d at alpha 0 is statically and dynamically stable: the in-phase part of
    Cm opposes theta (Cm_alpha < 0) and the quadrature part opposes q (Cmq + Cm_alphadot < 0).
    Checked on the last cycle by Fourier projection, independently of fosc.fit, then with the fit."""
    from fosc.fit import fit_case
    from fosc.history import read_history

    spec = load_spec("smoke")
    out = fcase.run_case(spec, "pitch", 0.0, tmp_path / "st", mesh=anf_tiny_mesh)
    h = read_history(out.history)
    n = spec.motion.steps_per_cycle
    last = h.data.iloc[-n:]  # one whole period, uniformly sampled
    w, A, k = h.attrs["omega"], h.attrs["amplitude"], h.attrs["reduced_frequency"]
    t, cm = last["time"].to_numpy(), last["Cm"].to_numpy()
    assert np.isfinite(cm).all()
    in_phase = 2.0 / n * np.sum(cm * np.sin(w * t)) / A  # ~ Cm_alpha
    quadrature = 2.0 / n * np.sum(cm * np.cos(w * t)) / (k * A)  # ~ Cmq + Cm_alphadot
    assert in_phase < 0, f"Cm rises with theta: {in_phase:.3g} per rad"
    assert quadrature < 0, f"pitch damping of the wrong sign: {quadrature:.3g}"
    assert np.ptp(cm) > 0.05

    fit = fit_case(h)
    c = fit.coefficients
    assert all(math.isfinite(c[key]) for key in ("Cm0", "Cm_alpha", "damping_sum"))
    assert c["Cm_alpha"] < 0 and c["damping_sum"] < 0
    assert c["Cm_alpha"] == pytest.approx(in_phase, rel=0.05)
    assert c["damping_sum"] == pytest.approx(quadrature, rel=0.05)
    assert fit.r2 > 0.99 and fit.n_cycles == spec.motion.cycles - spec.motion.transient_cycles


def test_completed_case_is_skipped_unless_forced(tmp_path, anf_tiny_mesh, smoke):
    from fosc.history import read_history

    st = tmp_path / "st"
    first = fcase.run_case(smoke, "plunge", 0.0, st, mesh=anf_tiny_mesh)
    assert first.status == "done"
    stamp = first.history.stat().st_mtime_ns
    case_dir = st / "cases" / "plunge_a0"
    log_size = (case_dir / "solver.log").stat().st_size
    again = fcase.run_case(smoke, "plunge", 0.0, st, mesh=anf_tiny_mesh)
    assert again.status == "skipped" and first.history.stat().st_mtime_ns == stamp
    assert (case_dir / "solver.log").stat().st_size == log_size  # the solver did not run
    forced = fcase.run_case(smoke, "plunge", 0.0, st, force=True, mesh=anf_tiny_mesh)
    assert forced.status == "done" and first.history.stat().st_mtime_ns != stamp
    # forced means from scratch: the old checkpoint was not resumed
    assert "restart = 0" in (case_dir / "solver.cfg").read_text()
    assert "restart from checkpoint" not in (case_dir / "solver.log").read_text()
    h = read_history(forced.history)
    assert h.complete and len(h.data) == N_STEPS
    kin, times = expected_kinematics(smoke, "plunge", 0.0)
    sig = kin.signals(times)
    np.testing.assert_allclose(h.data["theta"], 0.0, atol=0)
    for col in ("alpha", "alpha_dot", "h", "h_dot"):
        np.testing.assert_allclose(h.data[col], sig[col], rtol=1e-12, atol=1e-15, err_msg=col)


def test_steady_history_is_per_iteration(tmp_path, anf_tiny_mesh, smoke):
    from fosc.history import read_history

    out = fcase.run_case(smoke, "steady", 5.0, tmp_path / "st", mesh=anf_tiny_mesh)
    h = read_history(out.history)
    n_max = smoke.solver.settings["steady_max_iter"]
    n = len(h.data)
    assert out.name == "steady_a5" and h.complete and h.attrs["mode"] == "steady"
    raw = pd.read_csv(tmp_path / "st" / "cases" / "steady_a5" / "history.csv")
    assert n == len(raw) and 1 < n <= n_max
    if n < n_max:  # stopped early only because it converged
        assert h.data["res_final"].iloc[-1] <= smoke.solver.settings["steady_tol"] * h.data["res_final"].iloc[0]
    np.testing.assert_array_equal(h.data["time"], np.arange(1, n + 1))
    np.testing.assert_allclose(h.data["alpha"], math.radians(5.0))
    np.testing.assert_allclose(h.data[["theta", "q", "h", "h_dot"]], 0.0)
    np.testing.assert_array_equal(h.data["Cm"], raw["Cm"])
    assert np.isfinite(h.data["Cm"]).all()
    assert h.attrs["omega"] == 0.0 and h.attrs["cycles"] == 0


def test_diverged_case_keeps_partial_history(tmp_path, anf_tiny_mesh):
    """A real divergence (unstable LU-SGS settings): exit code 3, the rows so far kept as an
    incomplete history; with the cause fixed the same case runs from scratch and completes."""
    from fosc.history import read_history

    st = tmp_path / "st"
    bad = spec_with_settings(**UNSTABLE_STEADY)
    with pytest.raises(SolverError) as info:
        fcase.run_case(bad, "steady", 0.0, st, mesh=anf_tiny_mesh)
    assert info.value.exit_code == 3 and "diverged" in info.value.message
    assert "steady_a0" in info.value.message and "cfl" in info.value.hint
    path = st / "results" / "steady_a0.h5"
    h = read_history(path)
    assert not h.complete and h.attrs["status"].startswith("incomplete: ")
    assert "diverged" in h.attrs["status"]
    case_dir = st / "cases" / "steady_a0"
    raw = pd.read_csv(case_dir / "history.csv")
    n = len(h.data)
    assert n == len(raw) and 2 <= n < bad.solver.settings["steady_max_iter"]
    res = h.data["res_final"].to_numpy()
    assert np.isfinite(res[:-1]).all() and np.isfinite(h.data["Cm"].to_numpy()[:-1]).all()
    assert not np.isfinite(res[-1]) or res[-1] > 1e8 * res[0]  # the solver's divergence test
    assert "diverged" in (case_dir / "solver.log").read_text()
    case_json = json.loads((case_dir / "case.json").read_text())
    assert case_json["status"].startswith("incomplete: ") and "diverged" in case_json["status"]
    assert case_json["spec"]["solver"]["settings"]["lusgs_omega"] == UNSTABLE_STEADY["lusgs_omega"]

    good = load_spec("smoke")
    out = fcase.run_case(good, "steady", 0.0, st, mesh=anf_tiny_mesh)
    assert out.status == "done"
    assert "restart = 0" in (case_dir / "solver.cfg").read_text()  # a new config is never resumed
    h = read_history(path)
    assert h.complete and np.isfinite(h.data["Cm"]).all() and len(h.data) > n


def test_bad_input_fails_before_any_write(tmp_path, smoke):
    st = tmp_path / "st"
    for kw in (dict(mode="roll", alpha0_deg=0.0), dict(mode="pitch", alpha0_deg=95.0)):
        with pytest.raises(FoscError) as info:
            fcase.run_case(smoke, study_dir=st, **kw)
        assert info.value.exit_code == 2
    with pytest.raises(FoscError) as info:
        spec_with_settings(lusgs_omega=0.0)
    assert info.value.exit_code == 2 and "lusgs_omega" in info.value.message
    assert not st.exists()  # no mesh, no case directory, nothing


def test_sweep_reports_a_failed_case_and_keeps_the_others(tmp_path, anf_tiny_mesh, monkeypatch):
    """jobs = 2: one mesh for every case (from the study's cache), threads split between the jobs;
    the time-accurate cases diverge for real while the steady one completes; after the fix the
    re-run skips the finished case and completes the failed ones."""
    from fosc.history import read_history

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    mesh_calls = []  # a call counter around the real mesh stage (gmsh must not run per case)
    real_build = fcase.build_case_mesh

    def counted_build(spec, study, *args, **kwargs):
        mesh_calls.append(spec.motion.mode)
        return real_build(spec, study, *args, **kwargs)

    monkeypatch.setattr(fcase, "build_case_mesh", counted_build)
    bad = spec_with_settings(**UNSTABLE_INNER)
    modes = ["steady", "pitch", "flap"]
    res = run_sweep(bad, [0.0], modes, jobs=2, study_dir=st)
    assert [o.name for o in res.outcomes] == ["steady_a0", "pitch_a0", "flap_a0"]
    assert [o.status for o in res.outcomes] == ["done", "failed", "failed"]
    for o in res.failed:
        assert o.error is not None and o.error.exit_code == 3 and "diverged at time step" in o.message
        h = read_history(o.history)  # what the solver wrote before it gave up
        assert not h.complete and 1 <= len(h.data) < N_STEPS
    assert read_history(res.done[0].history).complete
    # one mesh for the whole sweep, looked up once before the jobs start: the seeded cache entry
    assert len(mesh_calls) == 1
    assert [p.name for p in (st / "meshes").iterdir()] == [anf_tiny_mesh.directory.name]
    threads = fcase.default_threads(2)
    for name in ("steady_a0", "pitch_a0", "flap_a0"):
        case_dir = st / "cases" / name
        info = json.loads((case_dir / "case.json").read_text())
        assert info["mesh"]["hash"] == anf_tiny_mesh.hash
        assert info["mesh"]["su2"] == str(st.absolute() / "meshes" / anf_tiny_mesh.directory.name / "mesh.su2")
        assert info["threads"] == threads
        assert f"threads = {threads}\n" in (case_dir / "solver.cfg").read_text()

    fixed = load_spec("smoke")
    again = run_sweep(fixed, [0.0], modes, jobs=2, study_dir=st)
    assert [o.status for o in again.outcomes] == ["skipped", "done", "done"]
    for o in again.done:
        h = read_history(o.history)
        assert h.complete and len(h.data) == N_STEPS and np.isfinite(h.data["Cm"]).all()
        assert "restart = 0" in (st / "cases" / o.name / "solver.cfg").read_text()


def test_sweep_validates_every_case_first(tmp_path, smoke):
    with pytest.raises(FoscError, match="alpha_deg"):
        run_sweep(smoke, [0.0, 95.0], ["pitch"], study_dir=tmp_path / "st")
    with pytest.raises(FoscError, match="roll"):
        run_sweep(smoke, [0.0], ["pitch", "roll"], study_dir=tmp_path / "st")
    assert not (tmp_path / "st").exists()


def test_concurrent_jobs_share_the_cores_without_oversubscribing():
    """However many jobs run at once, each solver gets at least one thread, together they never ask
    for more threads than cores (unless there are more jobs than cores), and a number of jobs that
    divides the cores uses them all."""
    cores = os.cpu_count() or 1
    for jobs in range(1, 2 * cores + 2):
        threads = fcase.default_threads(jobs)
        assert threads >= 1
        assert threads * jobs <= max(cores, jobs), (jobs, threads)
        if cores % jobs == 0:
            assert threads * jobs == cores, (jobs, threads)


def test_a_spec_without_threads_runs_one_case_on_every_core(tmp_path, anf_tiny_mesh, smoke):
    """[solver] threads = 0 (the default): a single `fosc run` uses all cores; a given number wins."""
    spec = fcase.prepare_spec(smoke, "pitch", 0.0)
    assert spec.solver.threads == 0
    assert fcase.make_job(spec, Study(tmp_path), anf_tiny_mesh).threads == (os.cpu_count() or 1)
    assert fcase.make_job(spec, Study(tmp_path), anf_tiny_mesh, threads=3).threads == 3


def test_results_dir_of(tmp_path):
    (tmp_path / "st" / "results").mkdir(parents=True)
    assert results_dir_of(tmp_path / "st") == tmp_path / "st" / "results"
    assert results_dir_of(tmp_path / "st" / "results") == tmp_path / "st" / "results"
    with pytest.raises(FoscError):
        results_dir_of(tmp_path / "nothing")
