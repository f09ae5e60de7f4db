"""Signals: meshing leaves the process's signal dispositions as they were (gmsh.initialize resets
them, which once let a SIGKILLed Dask worker take the test session down with SIGPIPE), and fosc
signals a recorded process only while it is still that process (pids are reused)."""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

from fosc.lock import CaseLock, _proc_start, interrupt_requested, interrupt_solvers, signal_process

# Run in a fresh interpreter: this test session has meshed already, so a reset disposition
# would show here whether or not this test's own meshing reset it.
MESH_THEN = textwrap.dedent("""
    import faulthandler, os, signal, sys
    from pathlib import Path

    import fosc.solver_adapters
    from fosc.case import build_case_mesh
    from fosc.layout import Study
    from fosc.spec import apply_overrides, load_spec

    def dispositions():  # the kernel's view, not the signal module's cache
        status = dict(line.split(":\\t") for line in open("/proc/self/status").read().splitlines()
                      if line.startswith(("SigIgn", "SigCgt")))
        return {k: int(v, 16) & 0x7FFFFFFF for k, v in status.items()}  # signals 1-31: libc uses 32+

    faulthandler.enable()  # as pytest does: handlers for SIGSEGV, SIGFPE, SIGBUS, SIGILL, SIGABRT
    before = dispositions()
    mesh = build_case_mesh(apply_overrides(load_spec("plate"), level="tiny"), Study(Path(sys.argv[1])))
    assert not mesh.cached and mesh.n_cells > 0
    print("same dispositions:", dispositions() == before, before, dispositions(), flush=True)
    r, w = os.pipe()
    os.close(r)
    try:
        os.write(w, b"to nobody")  # what a Dask scheduler does to the socket of a killed worker
    except BrokenPipeError:
        print("BrokenPipeError", flush=True)
""")


@pytest.fixture(scope="module")
def after_meshing(tmp_path_factory):
    """A fresh Python that builds a real gmsh mesh (plate, tiny), then reports its signal
    dispositions and writes to a pipe nobody reads."""
    study = tmp_path_factory.mktemp("mesh-signals")
    return subprocess.run([sys.executable, "-c", MESH_THEN, str(study)], capture_output=True, text=True,
                          timeout=300)


def test_a_process_that_meshed_gets_broken_pipe_errors_instead_of_being_killed(after_meshing):
    p = after_meshing
    assert p.returncode != -signal.SIGPIPE, "killed by SIGPIPE: meshing reset SIGPIPE to SIG_DFL"
    assert p.returncode == 0, p.stderr
    assert "BrokenPipeError" in p.stdout


def test_meshing_keeps_the_signal_dispositions_and_handlers_of_the_process(after_meshing):
    assert "same dispositions: True" in after_meshing.stdout, after_meshing.stdout + after_meshing.stderr


def _sleeper():
    p = subprocess.Popen(["sleep", "60"])
    start = _proc_start(p.pid)[0]
    assert start is not None
    return p, start


def test_a_pid_whose_start_time_differs_from_the_record_is_not_signalled():
    """The same number, another start time: what a recorded pid looks like once the process has
    ended and the number was given to a new one."""
    p, start = _sleeper()
    try:
        assert not signal_process(p.pid, start + 1, signal.SIGTERM)
        assert p.poll() is None
        assert signal_process(p.pid, start, signal.SIGTERM)
        assert p.wait(timeout=10) == -signal.SIGTERM
        assert not signal_process(p.pid, start, signal.SIGTERM)  # ended and reaped
    finally:
        p.kill()
        p.wait()


def test_interrupting_the_held_cases_signals_only_their_running_solvers(tmp_path):
    """Ctrl-C of a Dask sweep (each worker calls interrupt_solvers): the live solver of a held
    case gets SIGTERM (SIGINT may be ignored: a background job's children inherit that) and the
    lock is marked interrupted; a recorded solver pid now owned by another process (same pid,
    other start time) is left alone."""
    running, start = _sleeper()
    stranger, stranger_start = _sleeper()
    lock = CaseLock(tmp_path / "case")
    assert lock.acquire(wait=0)
    try:
        lock.add_child(running.pid)
        lock.children.append((stranger.pid, stranger_start - 1))  # an ended solver's reused pid
        assert interrupt_solvers() == 1
        assert running.wait(timeout=10) == -signal.SIGTERM
        assert stranger.poll() is None
        assert lock.interrupted.is_set() and interrupt_requested()
    finally:
        lock.release()
        for p in (running, stranger):
            p.kill()
            p.wait()


def test_a_solver_started_after_a_nested_case_lock_is_released_belongs_to_the_outer_lock(tmp_path):
    """An LFD group's lock held around a mode's own case lock (auto's fallback): a solver
    started after the inner lock is released is tied to the group's lock, so Ctrl-C reaches it
    and the group stays locked while it runs."""
    from fosc.lock import register_child

    group, case = CaseLock(tmp_path / "lfd_a0"), CaseLock(tmp_path / "pitch_a0")
    assert group.acquire(wait=0)
    try:
        assert case.acquire(wait=0)
        case.release()
        solver, start = _sleeper()
        try:
            register_child(solver.pid)
            assert group.children == [(solver.pid, start)]
            assert interrupt_solvers() == 1
            assert solver.wait(timeout=10) == -signal.SIGTERM
            assert interrupt_requested()  # the group's mark: its thread starts no further solver
        finally:
            solver.kill()
            solver.wait()
    finally:
        group.release()


def test_solver_log_holds_each_line_as_soon_as_the_solver_prints_it(tmp_path):
    """solver.log is the file a user follows during a run of hours (RANS): each line is on disk
    when it is handed on, not when a buffer fills."""
    import sys

    from solver_adapters.base import stream_subprocess

    log = tmp_path / "solver.log"
    seen = []
    code = "import sys\nfor i in range(3):\n    print(f'PROGRESS {i} 3 1.0', flush=True)\n"
    rc = stream_subprocess([sys.executable, "-c", code], tmp_path, log,
                           lambda line: seen.append((line, line in log.read_text())))
    assert rc == 0 and [s for _, s in seen] == [True, True, True]


def test_an_interruption_ends_with_the_lock_it_marked(tmp_path):
    """interrupt_solvers marks the held locks; once a marked lock is released, neither it (if
    taken again) nor a stale reference to it in this thread stops later work: found when a CI run's
    timed-out test left such a mark in the test process and the next solver start raised
    KeyboardInterrupt."""
    lock = CaseLock(tmp_path / "case")
    assert lock.acquire(wait=0)
    interrupt_solvers()
    assert interrupt_requested()
    lock.release()
    assert not interrupt_requested() and not lock.interrupted.is_set()
    assert lock.acquire(wait=0)
    try:
        assert not interrupt_requested()
    finally:
        lock.release()
