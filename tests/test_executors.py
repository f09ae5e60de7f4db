"""Sweeps through the executors with real parts: a dask.distributed LocalCluster with 2 worker
processes (a worker killed mid-case with SIGKILL), two sweeps over one study at once, a real
single-node Slurm, and the bundled solver on the tiny ANF mesh of the smoke spec; the LFD groups
(--method lfd | auto, one task per angle) on the plate tiny mesh."""
from __future__ import annotations

import json
import logging
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import seed_study_mesh
from fosc.executors import CaseTask, get_executor
from fosc.lock import LOCK_NAME, read_record, signal_process
from fosc.spec import apply_overrides, load_spec
from fosc.study import plan_sweep
from fosc.sweep import SweepObserver

pytestmark = [pytest.mark.slow, pytest.mark.cluster, pytest.mark.usefixtures("solver_available")]

MODES = ["pitch", "flap"]
COLUMNS = ("time", "theta", "alpha", "q", "h", "Cm", "CN", "CA")


class Recorder(SweepObserver):
    """A sweep observer that keeps what it was told (the CLI draws bars from the same calls)."""

    def __init__(self):
        self.lines, self.started, self.finished, self.steps = [], [], [], {}
        self.guard = threading.Lock()

    def message(self, text):
        with self.guard:
            self.lines.append(text)

    def case_started(self, name):
        with self.guard:
            self.started.append(name)

    def case_step(self, name, step, total, residual):
        with self.guard:
            self.steps[name] = (step, total)

    def case_finished(self, outcome):
        with self.guard:
            self.finished.append(outcome.name)


def smoke_spec(cycles: int = 2):
    return apply_overrides(load_spec("smoke"), cycles=cycles)


def tasks_for(spec, study: Path, mesh, threads=None):
    seed_study_mesh(study, mesh)
    return [CaseTask(s, str(study.absolute()), mesh=mesh, threads=threads)
            for s in plan_sweep(spec, [0.0], MODES)]


def histories(study: Path) -> dict:
    from fosc.history import read_history

    out = {}
    for p in sorted((study / "results").glob("*.h5")):
        h = read_history(p)
        assert h.complete, p
        out[p.stem] = h.data
    return out


def assert_same_results(a: Path, b: Path) -> None:
    ha, hb = histories(a), histories(b)
    assert sorted(ha) == sorted(hb) == sorted(f"{m}_a0" for m in MODES)
    for name in ha:
        assert len(ha[name]) == len(hb[name]), name
        for col in COLUMNS:
            np.testing.assert_allclose(hb[name][col], ha[name][col], rtol=1e-12, atol=1e-14,
                                       err_msg=f"{name}.{col}")


def local_and_dask_at_once(sweep, dask_address):
    """sweep(executor, recorder) -> outcomes, run by a local (--jobs 2) and a Dask executor started
    together (a barrier once both are up): the outcomes [local, dask] and their recorders."""
    recs, outs = [Recorder(), Recorder()], [None, None]
    barrier = threading.Barrier(2)

    def one(i, name, options):
        with get_executor(name, **options) as ex:
            barrier.wait()
            outs[i] = sweep(ex, recs[i])

    threads = [threading.Thread(target=one, args=(0, "local", {"jobs": 2})),
               threading.Thread(target=one, args=(1, "dask", {"scheduler": dask_address}))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(300)
    return outs, recs


def kill_dask_owner(case_dir: Path) -> int | None:
    """SIGKILL the Dask worker process (not its solver) that holds case_dir's lock: its pid, or
    None if no worker of this session's LocalCluster (a child of this process) holds it. The
    record's pid is signalled only while it is the process that wrote the record
    (signal_process): never a reused pid."""
    import psutil

    owner = read_record(case_dir / LOCK_NAME)
    if owner is None or "dask worker" not in owner.owner:
        return None
    status = dict(ln.split(":\t") for ln in Path("/proc/self/status").read_text().splitlines() if ":\t" in ln)
    handled = int(status["SigIgn"], 16) | int(status["SigCgt"], 16)
    # else the scheduler in this process, writing to the killed worker's socket, ends the session
    assert handled >> (signal.SIGPIPE - 1) & 1, "SIGPIPE is at SIG_DFL here: something reset it (tests/test_signals.py)"
    try:
        if psutil.Process(owner.pid).ppid() != os.getpid():
            return None
    except psutil.NoSuchProcess:
        return None
    return owner.pid if signal_process(owner.pid, owner.pid_start, signal.SIGKILL) else None


@pytest.fixture(scope="module")
def local_reference(tmp_path_factory, anf_tiny_mesh):
    """The same cases through --executor local with one solver thread (as each Dask worker
    below gets: 2 cores shared by 2 single-thread workers)."""
    refs = {}
    for cycles in (2, 4):
        study = tmp_path_factory.mktemp(f"local{cycles}") / "st"
        with get_executor("local", jobs=1) as ex:
            out = ex.run(tasks_for(smoke_spec(cycles), study, anf_tiny_mesh, threads=1), Recorder())
        assert sorted(o.status for o in out) == ["done", "done"]
        refs[cycles] = study
    return refs


@pytest.fixture(scope="module")
def dask_address():
    """A real LocalCluster: 2 worker processes of 1 thread each, behind nannies (a killed worker
    is restarted). allowed-failures = 0: the first lost worker turns the task into KilledWorker,
    so fosc's own retry is what brings the case back."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def test_a_dask_sweep_equals_the_local_sweep(tmp_path, anf_tiny_mesh, local_reference, dask_address):
    study = tmp_path / "st"
    rec = Recorder()
    with get_executor("dask", scheduler=dask_address) as ex:
        out = ex.run(tasks_for(smoke_spec(2), study, anf_tiny_mesh), rec)
    assert sorted((o.name, o.status) for o in out) == [("flap_a0", "done"), ("pitch_a0", "done")]
    assert sorted(rec.started) == sorted(rec.finished) == ["flap_a0", "pitch_a0"]
    assert all(step == total for step, total in rec.steps.values())  # progress came from the workers
    for name in ("pitch_a0", "flap_a0"):
        case_dir = study / "cases" / name
        assert "threads = 1\n" in (case_dir / "solver.cfg").read_text()  # 2 cores / 2 workers
        assert "dask worker tcp://" in (case_dir / "events.log").read_text()
        assert not (case_dir / LOCK_NAME).exists()
    assert_same_results(local_reference[2], study)


def test_a_worker_killed_mid_case_is_retried_from_its_checkpoint(tmp_path, anf_tiny_mesh, local_reference,
                                                                 dask_address):
    study = tmp_path / "st"
    rec = Recorder()
    victim = study / "cases" / "pitch_a0"
    result, killed = {}, {}

    def sweep():
        with get_executor("dask", scheduler=dask_address, retries=2) as ex:
            result["out"] = ex.run(tasks_for(smoke_spec(4), study, anf_tiny_mesh), rec)

    runner = threading.Thread(target=sweep)
    runner.start()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not killed:
        hist = victim / "history.csv"
        if (victim / "checkpoint.bin").exists() and hist.exists() and len(hist.read_text().splitlines()) > 8:
            pid = kill_dask_owner(victim)
            if pid is not None:
                killed["pid"] = pid
        time.sleep(0.05)
    runner.join(300)
    assert killed, "the case finished before a checkpoint could be caught"
    out = result["out"]
    assert sorted((o.name, o.status) for o in out) == [("flap_a0", "done"), ("pitch_a0", "done")]
    assert any("pitch_a0: its worker was lost" in line and "retry 1 of 2" in line for line in rec.lines)
    events = (victim / "events.log").read_text()
    assert f"took over from dask worker" in events and f"pid {killed['pid']} on" in events
    log = (victim / "solver.log").read_text()
    assert log.count("restart from checkpoint.bin: phase unsteady") == 1
    assert "restart from checkpoint" not in (study / "cases" / "flap_a0" / "solver.log").read_text()
    assert_same_results(local_reference[4], study)  # nothing lost, nothing duplicated


def test_two_sweeps_over_one_study_compute_each_case_once(tmp_path, anf_tiny_mesh, local_reference,
                                                          dask_address):
    """A local sweep and a Dask sweep started together over the same study: every case runs in
    exactly one of them (one solver start per case); the other waits for it and skips it."""
    study = tmp_path / "st"
    tasks = tasks_for(smoke_spec(2), study, anf_tiny_mesh, threads=1)
    outs, _ = local_and_dask_at_once(lambda ex, rec: ex.run(tasks, rec), dask_address)
    statuses = sorted(o.status for out in outs for o in out)
    assert statuses == ["done", "done", "skipped", "skipped"], statuses
    for name in ("pitch_a0", "flap_a0"):
        log = (study / "cases" / name / "solver.log").read_text()
        assert log.count("$ ") == 1, f"{name}: the solver started {log.count('$ ')} times"
        events = (study / "cases" / name / "events.log").read_text()
        # the runner, and the waiter if it got the lock before the history was complete
        assert 1 <= events.count(": acquired") <= 2 and "took over" not in events
    assert_same_results(local_reference[2], study)


# --- Slurm ------------------------------------------------------------------------------------
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def slurm(tmp_path_factory):
    """A real single-node Slurm (munged, slurmctld, slurmd) started by scripts/slurm-local.sh
    for this module and stopped after it; SLURM_CONF points sbatch/squeue at it."""
    import shutil
    import subprocess
    import tempfile

    if not shutil.which("slurmctld"):
        pytest.fail("Slurm is not installed: run scripts/install-system-deps.sh (slurm-wlm, munge)")
    state = Path(tempfile.mkdtemp(prefix="fosc-slurm-", dir="/tmp"))  # short: the munge socket is in it
    script = REPO / "scripts" / "slurm-local.sh"
    started = subprocess.run([str(script), "start", str(state)], capture_output=True, text=True,
                             env={**os.environ, "FOSC_SLURM_OWNER_PID": str(os.getpid())})
    assert started.returncode == 0, started.stderr
    old = os.environ.get("SLURM_CONF")
    os.environ["SLURM_CONF"] = str(state / "slurm.conf")
    try:
        yield state
    finally:
        subprocess.run([str(script), "stop", str(state)], capture_output=True, text=True)
        if old is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = old
        shutil.rmtree(state, ignore_errors=True)


def test_a_slurm_sweep_runs_as_slurm_jobs_and_equals_the_local_sweep(tmp_path, anf_tiny_mesh, local_reference,
                                                                     slurm):
    import subprocess

    study = tmp_path / "st"
    rec, seen, stop = Recorder(), set(), threading.Event()

    def watch_queue():  # what a user sees in `squeue` while the sweep runs
        while not stop.is_set():
            q = subprocess.run(["squeue", "-h", "-o", "%i %j %T %C"], capture_output=True, text=True)
            seen.update(tuple(line.split()) for line in q.stdout.splitlines())
            time.sleep(0.2)

    watcher = threading.Thread(target=watch_queue)
    watcher.start()
    try:
        cluster = {"cores": 1, "memory": "1GB", "walltime": "00:10:00", "max_jobs": 2,
                   "job_extra_directives": ["--comment=fosc-test"]}
        with get_executor("slurm", cluster=cluster, study_root=study) as ex:
            script = ex.job_script()
            out = ex.run(tasks_for(smoke_spec(2), study, anf_tiny_mesh), rec)
    finally:
        stop.set()
        watcher.join()
    assert "#SBATCH --cpus-per-task=1" in script and "#SBATCH --comment=fosc-test" in script
    assert sorted((o.name, o.status) for o in out) == [("flap_a0", "done"), ("pitch_a0", "done")]
    running = {job for job, name, state, cpus in seen if name == "fosc" and state == "RUNNING"}
    assert len(running) >= 1, f"no fosc job was seen running in squeue: {seen}"
    # the controller's record of the finished jobs (jobcomp/filetxt; sacct needs slurmdbd)
    comp = (slurm / "jobcomp.log").read_text()
    for job in running:
        assert f"JobId={job} " in comp and "Name=fosc " in comp
    for name in ("pitch_a0", "flap_a0"):
        owner = (study / "cases" / name / "events.log").read_text()
        assert "slurm job " in owner and "dask worker tcp://" in owner
        assert "threads = 1\n" in (study / "cases" / name / "solver.cfg").read_text()
    assert_same_results(local_reference[2], study)


# --- two `fosc run` of one case --------------------------------------------------------------
def test_two_runs_of_one_case_one_computes_the_others_skip_or_wait(tmp_path, anf_tiny_mesh):
    """While one `fosc run` computes a case, a second with --wait 0 skips it at once and a
    third waits for it and then finds it complete; the solver ran once."""
    import shutil
    import subprocess
    import sys

    study = tmp_path / "st"
    seed_study_mesh(study, anf_tiny_mesh)
    exe = Path(sys.executable).parent / "fosc"
    args = [str(exe if exe.exists() else shutil.which("fosc")), "run", "--case", "smoke", "--mode", "pitch",
            "--alpha", "0", "--cycles", "4", "--steps-per-cycle", "36", "--threads", "1", "--study", str(study)]
    case_dir = study / "cases" / "pitch_a0"
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (case_dir / LOCK_NAME).exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    assert (case_dir / LOCK_NAME).exists(), first.communicate()
    # both start while the first computes (the case takes tens of seconds, a start one or two)
    others = [subprocess.Popen(args + ["--wait", w], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
              for w in ("0", "300")]
    done = []
    for p in others:
        p_out, p_err = p.communicate(timeout=330)
        done.append(subprocess.CompletedProcess(p.args, p.returncode, p_out, p_err))
    skipper, waiter = done
    out, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert skipper.returncode == 0, skipper.stderr
    assert "pitch_a0: skipped, being computed by fosc run (pid" in skipper.stdout
    assert waiter.returncode == 0, waiter.stderr
    assert f"pitch_a0: being computed by fosc run (pid {first.pid} on" in waiter.stderr and "waiting" in waiter.stderr
    assert "pitch_a0: skipped, complete history exists" in waiter.stdout
    log = (case_dir / "solver.log").read_text()
    assert log.count("$ ") == 1  # one solver start
    assert not (case_dir / LOCK_NAME).exists()


def test_lfd_run_with_wait_0_skips_an_angle_another_process_holds(tmp_path, anf_tiny_mesh):
    """`fosc run --method lfd --wait 0` while another process holds the angle's LFD case (a real
    case lock, taken here): it answers at once that the case is being computed, runs no solver,
    and leaves the other process's lock in place."""
    import shutil
    import subprocess
    import sys

    from fosc.lfd_case import lfd_case_name
    from fosc.lock import CaseLock

    study = tmp_path / "st"
    seed_study_mesh(study, anf_tiny_mesh)
    lfd_dir = study / "cases" / lfd_case_name(0.0)
    lfd_dir.mkdir(parents=True)
    held = CaseLock(lfd_dir, owner="the test")
    assert held.acquire(wait=0)
    try:
        exe = Path(sys.executable).parent / "fosc"
        args = [str(exe if exe.exists() else shutil.which("fosc")), "run", "--case", "smoke", "--mode", "pitch",
                "--alpha", "0", "--method", "lfd", "--threads", "1", "--wait", "0", "--study", str(study)]
        p = subprocess.run(args, capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert "pitch_a0: skipped, being computed by the test" in p.stdout, p.stdout + p.stderr
        assert not (lfd_dir / "solver.log").exists()  # no solver started
        assert read_record(lfd_dir / LOCK_NAME).owner == "the test"
    finally:
        held.release()


def test_ctrl_c_stops_a_dask_sweep_and_the_rerun_completes_it(tmp_path, anf_tiny_mesh, local_reference,
                                                              dask_address):
    """SIGINT to `fosc sweep --executor dask`: exit 130, the running solvers on the workers are
    stopped (their locks released, partial histories kept), and the same command again
    finishes the study with the numbers of a clean run."""
    import shutil
    import subprocess
    import sys

    from fosc.history import read_history

    study = tmp_path / "st"
    seed_study_mesh(study, anf_tiny_mesh)
    exe = Path(sys.executable).parent / "fosc"
    args = [str(exe if exe.exists() else shutil.which("fosc")), "sweep", "--case", "smoke", "--alphas", "0",
            "--modes", ",".join(MODES), "--cycles", "4", "--executor", "dask", "--scheduler", dask_address,
            "--study", str(study)]
    sweep = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    hist = study / "cases" / "pitch_a0" / "history.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (hist.exists() and len(hist.read_text().splitlines()) > 4):
        time.sleep(0.05)
    sweep.send_signal(signal.SIGINT)
    out, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 130, err
    assert "error: interrupted" in err and "Traceback" not in err
    deadline = time.monotonic() + 30  # the workers stop their solvers and release the cases
    locks = lambda: [m for m in MODES if (study / "cases" / f"{m}_a0" / LOCK_NAME).exists()]  # noqa: E731
    while locks() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert locks() == []
    partial = study / "results" / "pitch_a0.h5"
    assert not partial.exists() or not read_history(partial).complete
    again = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert_same_results(local_reference[4], study)


# --- LFD groups (--method lfd | auto): one task per angle ---------------------------------------
LFD_ALPHAS = [0.0, 10.0]
LFD_CASES = sorted(f"{m}_a{a:g}" for a in LFD_ALPHAS for m in MODES)


def plate_lfd_spec():
    """The plate tiny (1990 cells) by the LFD: about a second of solver per angle."""
    return apply_overrides(load_spec("plate"), method="lfd", level="tiny")


def lfd_study(root: Path, mesh_cache) -> Path:
    from fosc.case import build_case_mesh
    from fosc.layout import Study

    seed_study_mesh(root, build_case_mesh(plate_lfd_spec(), Study(mesh_cache)))
    return root


def assert_same_lfd_records(a: Path, b: Path) -> None:
    """The same LFD records (every column) and the same derivatives from `fosc separate`."""
    from fosc.history import read_history
    from fosc.separate import separate

    for name in LFD_CASES:
        ha, hb = (read_history(s / "results" / f"{name}.h5") for s in (a, b))
        assert ha.complete and hb.complete and ha.attrs["method"] == hb.attrs["method"] == "lfd"
        for col in ha.data.columns:
            np.testing.assert_allclose(hb.data[col], ha.data[col], rtol=1e-12, atol=0, err_msg=f"{name}.{col}")
    ra, rb = (separate(s / "results") for s in (a, b))
    for alpha in LFD_ALPHAS:
        for d in ("Cm_alpha_pitch", "damping_sum", "Cmq", "Cm_alphadot"):
            assert rb.row(alpha)[d] == pytest.approx(ra.row(alpha)[d], rel=1e-12, abs=0), (alpha, d)


@pytest.fixture(scope="module")
def lfd_local(tmp_path_factory, mesh_cache):
    """`fosc sweep --method lfd --alphas 0,10 --modes pitch,flap --jobs 2` on this machine, and
    whether both angles' LFD case directories were ever locked at the same moment (a lock is
    held while its LFD solver runs)."""
    from fosc.sweep import run_sweep

    study = lfd_study(tmp_path_factory.mktemp("lfd-local") / "st", mesh_cache)
    locks = [study / "cases" / f"lfd_a{a:g}" / LOCK_NAME for a in LFD_ALPHAS]
    both, stop = threading.Event(), threading.Event()

    def watch():
        while not stop.is_set() and not both.is_set():
            if all(p.exists() for p in locks):
                both.set()
            time.sleep(0.005)

    rec, watcher = Recorder(), threading.Thread(target=watch)
    watcher.start()
    try:
        res = run_sweep(plate_lfd_spec(), LFD_ALPHAS, MODES, jobs=2, study_dir=study, observer=rec)
    finally:
        stop.set()
        watcher.join()
    return study, res, rec, both.is_set()


def test_local_jobs_run_the_lfd_groups_of_two_angles_at_once(lfd_local):
    """--jobs 2: the two angles' LFD runs overlap in time (both LFD case directories locked at
    once; their lock events), each solver with its share of the cores."""
    from fosc.case import default_threads

    study, res, rec, overlapped = lfd_local
    assert sorted((o.name, o.status) for o in res.outcomes) == [(n, "done") for n in LFD_CASES]
    assert sorted(rec.started) == sorted(rec.finished) == LFD_CASES
    assert overlapped, "the LFD groups of the two angles ran one after the other"
    stamps = {}
    for a in ("0", "10"):
        case = study / "cases" / f"lfd_a{a}"
        lines = (case / "events.log").read_text().splitlines()
        stamps[a] = [next(ln.split()[0] for ln in lines if ln.endswith(what)) for what in (": acquired", ": released")]
        assert json.loads((case / "case.json").read_text())["threads"] == default_threads(2)
    assert stamps["0"][0] <= stamps["10"][1] and stamps["10"][0] <= stamps["0"][1], stamps  # 1 s resolution


def test_lfd_groups_run_on_dask_workers_and_equal_the_local_sweep(tmp_path, mesh_cache, lfd_local, dask_address):
    """--method lfd through --executor dask: each angle's LFD run is a task on a worker (its lock
    events name the worker, not this process), the observer hears every case start, progress
    and finish, and the records equal those of the local sweep."""
    from fosc.sweep import run_sweep

    study = lfd_study(tmp_path / "st", mesh_cache)
    rec = Recorder()
    with get_executor("dask", scheduler=dask_address) as ex:
        res = run_sweep(plate_lfd_spec(), LFD_ALPHAS, MODES, study_dir=study, observer=rec, executor=ex)
    assert sorted((o.name, o.status) for o in res.outcomes) == [(n, "done") for n in LFD_CASES]
    assert sorted(rec.started) == sorted(rec.finished) == LFD_CASES
    assert sorted(rec.steps) == LFD_CASES  # progress events from the workers, for each case of a group
    for a in ("0", "10"):
        case = study / "cases" / f"lfd_a{a}"
        events = (case / "events.log").read_text()
        assert events.count(": acquired") == 1 and "dask worker tcp://" in events
        assert f"pid {os.getpid()} " not in events  # not the client
        assert "threads = 1\n" in (case / "solver.cfg").read_text()  # 2 cores / 2 workers
        assert not (case / LOCK_NAME).exists()
    assert_same_lfd_records(lfd_local[0], study)


def test_a_failing_lfd_group_fails_its_cases_and_the_other_group_completes(tmp_path, mesh_cache, dask_address):
    """An angle whose LFD case directory cannot be made (a file in its place) fails its two
    cases, with the reason; the other angle's group on the same cluster completes."""
    from fosc.sweep import run_sweep

    study = lfd_study(tmp_path / "st", mesh_cache)
    (study / "cases").mkdir()
    (study / "cases" / "lfd_a10").write_text("in the way\n")
    rec = Recorder()
    with get_executor("dask", scheduler=dask_address) as ex:
        res = run_sweep(plate_lfd_spec(), LFD_ALPHAS, MODES, study_dir=study, observer=rec, executor=ex)
    status = {o.name: o.status for o in res.outcomes}
    assert status == {"pitch_a0": "done", "flap_a0": "done", "pitch_a10": "failed", "flap_a10": "failed"}
    for o in res.failed:
        assert "lfd_a10" in o.message and "FileExistsError" in o.message, o.message
    assert sorted(rec.finished) == LFD_CASES


def test_two_sweeps_over_one_study_compute_each_lfd_group_once(tmp_path, mesh_cache, lfd_local, dask_address):
    """A local and a Dask --method lfd sweep started together over one study: each angle's LFD
    solver runs once, in one of them; the other finds the group locked, waits for it at the
    end and skips its cases."""
    from fosc.sweep import run_sweep

    study = lfd_study(tmp_path / "st", mesh_cache)
    outs, recs = local_and_dask_at_once(
        lambda ex, rec: run_sweep(plate_lfd_spec(), LFD_ALPHAS, MODES, study_dir=study, observer=rec, executor=ex,
                                  threads=1).outcomes, dask_address)
    statuses = sorted(o.status for out in outs for o in out)
    assert statuses == ["done"] * 4 + ["skipped"] * 4, statuses
    for rec in recs:
        assert sorted(rec.finished) == LFD_CASES  # each case reported once per sweep
    for a in ("0", "10"):
        case = study / "cases" / f"lfd_a{a}"
        log = (case / "solver.log").read_text()
        assert log.count("$ ") == 1, f"lfd_a{a}: the solver started {log.count('$ ')} times"
        assert "took over" not in (case / "events.log").read_text()
    assert_same_lfd_records(lfd_local[0], study)


def test_the_auto_fallback_runs_on_the_worker_of_its_group(tmp_path, mesh_cache, dask_address):
    """--method auto with a steady start cut short (plate tiny, 20 iterations: not converged):
    the modes fall back to the time domain inside the group's task, on the worker that holds
    the angle's LFD case, and the worker's note reaches the client."""
    from conftest import spec_with_settings
    from fosc.history import read_history
    from fosc.sweep import run_sweep

    spec = apply_overrides(spec_with_settings("plate", steady_max_iter=20, inner_max_iter=5), method="auto",
                           level="tiny", cycles=2, steps_per_cycle=8)
    study = lfd_study(tmp_path / "st", mesh_cache)
    rec = Recorder()
    with get_executor("dask", scheduler=dask_address) as ex:
        res = run_sweep(spec, [0.0], MODES, study_dir=study, observer=rec, executor=ex)
    assert [(o.name, o.status) for o in res.outcomes] == [("pitch_a0", "done"), ("flap_a0", "done")]

    def owner(case):
        line = (study / "cases" / case / "events.log").read_text().splitlines()[0]
        assert line.endswith(": acquired") and "dask worker tcp://" in line, line
        return line.split(" ", 1)[1].rsplit(":", 1)[0]  # host, pid and owner

    assert owner("pitch_a0") == owner("flap_a0") == owner("lfd_a0")
    for o in res.outcomes:
        assert read_history(o.history).attrs["method"] == "time_domain"
        assert any(line.startswith(f"{o.name}: auto: steady start unsteady") for line in rec.lines), rec.lines
        assert rec.steps[o.name][0] == rec.steps[o.name][1]  # its own time-domain run's progress


def test_a_worker_killed_mid_lfd_group_is_retried_and_completes_it(tmp_path, anf_tiny_mesh, dask_address):
    """The worker running an angle's LFD solver (ANF tiny, 80 GMRES iterations per mode) is
    killed during the first linear solve: the group is resubmitted, the retry takes over the
    stale lock of the LFD case directory and the records equal a clean local run's."""
    from conftest import spec_with_settings
    from fosc.sweep import run_sweep

    spec = apply_overrides(spec_with_settings("smoke", lfd_max_iter=80), method="lfd")
    ref = tmp_path / "ref"
    seed_study_mesh(ref, anf_tiny_mesh)
    assert [o.status for o in run_sweep(spec, [0.0], MODES, study_dir=ref, threads=1).outcomes] == ["done"] * 2
    study = tmp_path / "st"
    seed_study_mesh(study, anf_tiny_mesh)
    rec, result, killed = Recorder(), {}, {}
    victim = study / "cases" / "lfd_a0"

    def sweep():
        with get_executor("dask", scheduler=dask_address, retries=2) as ex:
            result["res"] = run_sweep(spec, [0.0], MODES, study_dir=study, observer=rec, executor=ex)

    runner = threading.Thread(target=sweep)
    runner.start()
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not killed and runner.is_alive():
        if (victim / "lfd_result.csv.tmp").exists():  # the solver's linear solves are running
            pid = kill_dask_owner(victim)
            if pid is not None:
                killed["pid"] = pid
        time.sleep(0.02)
    runner.join(300)
    assert killed, "the group finished before its linear solve could be caught"
    outs = result["res"].outcomes
    assert [(o.name, o.status) for o in outs] == [("pitch_a0", "done"), ("flap_a0", "done")], [o.message for o in outs]
    assert any("lfd_a0: its worker was lost" in line and "retry 1 of 2" in line for line in rec.lines), rec.lines
    events = (victim / "events.log").read_text()
    assert "took over from dask worker" in events and f"pid {killed['pid']} on" in events
    assert (victim / "solver.log").read_text().count("restart from checkpoint.bin: phase steady") == 1
    from fosc.history import read_history

    for name in ("pitch_a0", "flap_a0"):
        a, b = (read_history(s / "results" / f"{name}.h5").data for s in (ref, study))
        for col in a.columns:
            np.testing.assert_allclose(b[col], a[col], rtol=1e-12, atol=0, err_msg=f"{name}.{col}")


def test_lfd_groups_run_as_slurm_jobs_and_equal_the_local_sweep(tmp_path, mesh_cache, lfd_local, slurm):
    """--method lfd through --executor slurm: each angle's group is a task of a worker in a
    Slurm job (its lock events name the job), and the records equal the local sweep's."""
    from fosc.sweep import run_sweep

    study = lfd_study(tmp_path / "st", mesh_cache)
    cluster = {"cores": 1, "memory": "1GB", "walltime": "00:10:00", "max_jobs": 2}
    with get_executor("slurm", cluster=cluster, study_root=study) as ex:
        res = run_sweep(plate_lfd_spec(), LFD_ALPHAS, MODES, study_dir=study, observer=Recorder(), executor=ex)
    assert sorted((o.name, o.status) for o in res.outcomes) == [(n, "done") for n in LFD_CASES]
    for a in ("0", "10"):
        events = (study / "cases" / f"lfd_a{a}" / "events.log").read_text()
        assert "slurm job " in events and "dask worker tcp://" in events
    assert_same_lfd_records(lfd_local[0], study)
