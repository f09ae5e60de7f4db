"""The `fosc` command line: help, exit codes, messages on stderr, nothing written on bad input."""
from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w
from typer.testing import CliRunner

from fosc.cli.app import app
from fosc.spec import cases_dir

COMMANDS = ("mesh", "run", "sweep", "separate", "report", "import", "doctor", "demo")


def fosc_exe() -> str:
    exe = Path(sys.executable).parent / "fosc"
    return str(exe) if exe.exists() else shutil.which("fosc")


def fosc(*args, cwd=None, env=None):
    return subprocess.run([fosc_exe(), *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          env={**os.environ, **(env or {})}, timeout=120)


class Out:
    def __init__(self, r):
        self.returncode, self.stdout, self.stderr = r.exit_code, r.stdout, r.stderr
        self.exception = r.exception


def invoke(*args) -> Out:
    """In-process run of the CLI (fast); stdout and stderr kept apart."""
    return Out(CliRunner().invoke(app, [str(a) for a in args]))


def snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture()
def study(tmp_path):
    """An existing study with a file in it that a failing command must leave alone."""
    st = tmp_path / "study"
    (st / "results").mkdir(parents=True)
    (st / "results" / "notes.txt").write_text("keep me\n")
    return st


def spec_file(tmp_path, edit) -> Path:
    data = tomllib.loads((cases_dir() / "smoke.toml").read_text())
    edit(data)
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_help_lists_every_command():
    r = fosc("--help")
    assert r.returncode == 0, r.stderr
    for cmd in COMMANDS:
        assert f" {cmd} " in r.stdout or f" {cmd}\n" in r.stdout, cmd
    for cmd in COMMANDS:
        sub = invoke(cmd, "--help")
        assert sub.returncode == 0, (cmd, sub.stderr)
        assert "--study" in sub.stdout, cmd
        # a command that reads a case spec offers --case; separate and report read only histories
        assert ("--case" in sub.stdout) == (cmd not in ("separate", "report")), cmd


def test_mode_and_solver_choices_come_from_the_registries():
    from fosc.motion import MODES
    from fosc.solver_adapters import adapter_names

    out = CliRunner().invoke(app, ["run", "--help"]).output
    assert "|".join(MODES) in out
    assert "|".join(adapter_names()) in out


def test_version():
    r = CliRunner().invoke(app, ["--version"])
    assert r.exit_code == 0 and "fosc" in r.output


@pytest.mark.parametrize("args, field", [
    (["run", "--alpha", "95"], "alpha"),
    (["run", "--alpha", "-120"], "alpha"),
    (["run", "--amplitude", "0"], "amplitude"),
    (["run", "--amplitude", "12"], "amplitude"),
    (["run", "--steps-per-cycle", "4"], "steps_per_cycle"),
    (["run", "--mode", "roll"], "mode"),
    (["run", "--level", "huge"], "level"),
    (["run", "--solver", "fluent"], "solver"),
    (["run", "--cycles", "1"], "transient_cycles"),
    (["sweep", "--alphas", "0,95"], "alpha"),
    (["sweep", "--modes", "pitch,roll"], "mode"),
    (["sweep", "--alphas", "zero"], "alphas"),
    (["mesh", "--level", "huge"], "level"),
    (["run", "--case", "no-such-spec.toml"], "case"),
])
def test_bad_input_exits_2_and_leaves_the_study_alone(study, args, field):
    before = snapshot(study)
    r = invoke(*args, "--study", study)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert field in r.stderr
    assert snapshot(study) == before


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["motion"].update(frobnicate=1), "motion.frobnicate"),
    (lambda d: d.pop("mesh"), "mesh"),
    (lambda d: d["flow"].update(velocity=530.0), "flow.velocity"),
    (lambda d: d["motion"].update(alpha_deg=95.0), "motion.alpha_deg"),
    (lambda d: d["solver"]["settings"].update(order=3), "solver.settings.order"),
])
def test_bad_case_spec_exits_2_with_the_field_name(tmp_path, study, edit, field):
    case = spec_file(tmp_path, edit)
    before = snapshot(study)
    for cmd in (["run", "--mode", "pitch"], ["sweep"], ["mesh"]):
        r = invoke(*cmd, "--case", case, "--study", study)
        assert r.returncode == 2, (cmd, r.stdout, r.stderr)
        assert r.stderr.startswith("error: ") and field in r.stderr and "hint: " in r.stderr
    assert snapshot(study) == before


def test_console_script_bad_input_exits_2(study):
    """The installed `fosc` script itself: exit code 2, message and hint on stderr only."""
    before = snapshot(study)
    r = fosc("run", "--alpha", "95", "--study", study)
    assert r.returncode == 2
    assert r.stderr.startswith("error: ") and "alpha_deg" in r.stderr and "90" in r.stderr
    assert "hint: " in r.stderr and "error" not in r.stdout
    r = fosc("run", "--mode", "roll", "--study", study)
    assert r.returncode == 2 and "mode" in r.stderr
    assert snapshot(study) == before


def test_separate_without_results_exits_2(tmp_path):
    r = invoke("separate", tmp_path / "nothing")
    assert r.returncode == 2 and "error: " in r.stderr


@pytest.mark.parametrize("cmd", ["separate", "report"])
def test_separate_and_report_take_no_case_spec(tmp_path, cmd):
    """The histories carry their spec: a --case given to these commands is an error, not ignored."""
    r = invoke(cmd, tmp_path, "--case", "anf")
    assert r.returncode == 2 and "--case" in r.stderr


def test_import_missing_file_exits_2(study):
    before = snapshot(study)
    r = invoke("import", study / "nope.csv", "--mode", "pitch", "--alpha", "0", "--study", study)
    assert r.returncode == 2 and "nope.csv" in r.stderr
    assert snapshot(study) == before


def test_doctor_lists_solvers():
    from fosc.solver_adapters import adapter_names

    r = invoke("doctor")
    assert r.returncode == 0, r.stderr
    for name in adapter_names():
        assert name in r.stdout
    assert "gmsh" in r.stdout


def test_run_skip_and_separate_with_the_real_solver(tmp_path, anf_tiny_mesh, solver_available):
    """`fosc run` -> history -> `fosc separate` with the bundled solver on the tiny ANF mesh
    (the study's mesh cache is seeded with the session's gmsh mesh)."""
    import pandas as pd

    from conftest import seed_study_mesh
    from fosc.history import read_history

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    for mode in ("pitch", "plunge"):
        r = invoke("run", "--case", "smoke", "--mode", mode, "--alpha", "0", "--study", st)
        assert r.returncode == 0, (r.stdout, r.stderr)
        assert f"{mode}_a0: complete, 24 rows -> " in r.stdout
        assert "fit over 1 cycle(s): " in r.stdout and "Cm_alpha = -" in r.stdout
        assert read_history(st / "results" / f"{mode}_a0.h5").complete
    assert [p.name for p in (st / "meshes").iterdir()] == [anf_tiny_mesh.directory.name]  # no new mesh
    stamp = (st / "results" / "pitch_a0.h5").stat().st_mtime_ns
    r = invoke("run", "--case", "smoke", "--mode", "pitch", "--alpha", "0", "--study", st)
    assert r.returncode == 0 and "skipped" in r.stdout and "--force" in r.stdout
    assert (st / "results" / "pitch_a0.h5").stat().st_mtime_ns == stamp
    r = invoke("separate", st)
    assert r.returncode == 0, (r.stdout, r.stderr)
    der = pd.read_csv(st / "results" / "derivatives.csv")
    assert len(der) == 1 and der["alpha_deg"].iloc[0] == 0
    for col in ("Cm_alpha_pitch", "damping_sum", "Cm_alphadot", "Cmq"):
        assert math.isfinite(der[col].iloc[0]), col
    assert der["Cm_alpha_pitch"].iloc[0] < 0 and der["damping_sum"].iloc[0] < 0
    assert (st / "results" / "fits.csv").exists() and (st / "results" / "derivatives.h5").exists()


def test_sweep_with_a_diverging_case_exits_3_and_keeps_the_rest(tmp_path, anf_tiny_mesh,
                                                                       solver_available):
    """A real divergence in the time-accurate phase (LU-SGS omega 0.05, CFL 1e4) while the steady
    case, which never runs inner iterations, completes."""
    from conftest import seed_study_mesh
    from fosc.history import read_history

    def unstable(d):
        d["solver"]["settings"].update(lusgs_omega=0.05, cfl_min=1.0, cfl_max=2.0, cfl_inner=1e4)

    case = spec_file(tmp_path, unstable)
    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    r = invoke("sweep", "--case", case, "--modes", "steady,pitch", "--alphas", "0", "--study", st)
    assert r.returncode == 3, (r.stdout, r.stderr)
    assert "1 done, 0 skipped, 1 failed" in r.stdout
    assert "error: 1 of 2 case(s) failed: pitch_a0" in r.stderr and "hint: " in r.stderr
    assert "diverged at time step" in r.stderr
    assert read_history(st / "results" / "steady_a0.h5").complete
    assert not read_history(st / "results" / "pitch_a0.h5").complete
    r = invoke("separate", st)
    assert "skipped (incomplete history)" in r.stderr and "pitch_a0.h5" in r.stderr


def _rows(csv: Path) -> int:
    try:
        return max(0, len(csv.read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _signal_after_rows(cmd: list[str], csv: Path, rows: int, send, stdout, stderr,
                       ignore_sigint: bool = False) -> tuple[subprocess.Popen, int]:
    """Start `cmd` in its own session, wait until `csv` has `rows` rows, then `send(proc)` (a signal
    to fosc or to its group) and wait for fosc to end; (the process, its exit code). fosc still
    running after 60 s is killed with its group; what else of the group outlives fosc is the
    caller's to check. ignore_sigint: start fosc with SIGINT ignored, as a script's background
    job (`fosc sweep ... &`) is, and as its solvers then are."""
    import signal
    import time

    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    proc = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, start_new_session=True, preexec_fn=ignore)
    try:
        deadline = time.monotonic() + 120
        while _rows(csv) < rows and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        assert proc.poll() is None, f"fosc {cmd[1]} ended before it could be signalled"
        send(proc)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc, rc


def _assert_nothing_left_running(proc: subprocess.Popen) -> None:
    """Half a second after fosc (started in its own session) ended, nothing of its process group
    is left: no worker, no solver. Whatever is left is killed, so that a failure leaks nothing."""
    import signal
    import time

    time.sleep(0.5)
    try:
        with pytest.raises(ProcessLookupError):
            os.killpg(proc.pid, 0)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def _slow_smoke_spec(tmp_path: Path) -> str:
    """The smoke spec with every time step held to 30 inner iterations: a step takes ~0.1 s instead
    of ~0.01 s, so a signal sent a few steps in surely lands before the run ends."""
    from fosc.spec import resolve_case_path

    text = resolve_case_path("smoke").read_text()
    assert "inner_max_iter = 4\ninner_tol = 1e-2" in text
    spec = tmp_path / "smoke-slow.toml"
    spec.write_text(text.replace("inner_max_iter = 4\ninner_tol = 1e-2", "inner_max_iter = 30\ninner_tol = 1e-12"))
    return str(spec)


@pytest.mark.parametrize("how", ["ctrl-c", "term", "kill"])
def test_interrupted_run_resumes_from_checkpoint(tmp_path, anf_tiny_mesh, solver_available, how):
    """`fosc run` stopped a few time steps in (ctrl-c: SIGINT to fosc; term: SIGTERM to fosc, as
    `kill` or a batch scheduler's time limit sends it; kill: SIGKILL to fosc and the solver, like a
    crash), then the same command again: it resumes from checkpoint.bin and ends with one row per
    time step, the rows before the checkpoint unchanged."""
    import signal
    import time

    import numpy as np
    import pandas as pd

    from conftest import seed_study_mesh
    from fosc.history import read_history

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    n_steps, every = 2 * 24, 6  # smoke spec: checkpoint_every = 6
    cmd = [fosc_exe(), "run", "--case", _slow_smoke_spec(tmp_path), "--mode", "pitch", "--alpha", "0",
           "--steps-per-cycle", "24", "--threads", "1", "--study", str(st)]
    case_dir = st / "cases" / "pitch_a0"
    csv = case_dir / "history.csv"
    sends = {"ctrl-c": lambda p: p.send_signal(signal.SIGINT),
             "term": lambda p: p.send_signal(signal.SIGTERM),  # to fosc alone: it must stop its solver itself
             "kill": lambda p: os.killpg(p.pid, signal.SIGKILL)}
    with open(tmp_path / "out1", "w") as out, open(tmp_path / "err1", "w") as err:
        _, rc = _signal_after_rows(cmd, csv, every + 2, sends[how], out, err)
    time.sleep(0.3)
    before = pd.read_csv(csv)
    time.sleep(0.3)
    assert len(pd.read_csv(csv)) == len(before), "the solver kept running after fosc stopped"
    assert every + 2 <= len(before) < n_steps
    assert (case_dir / "checkpoint.bin").exists()
    hist = st / "results" / "pitch_a0.h5"
    if how in ("ctrl-c", "term"):
        assert rc == (130 if how == "ctrl-c" else 143)
        stderr = (tmp_path / "err1").read_text()
        assert ("error: interrupted" if how == "ctrl-c" else "error: terminated") in stderr
        assert "hint: re-run the same command" in stderr
        partial = read_history(hist)
        assert not partial.complete and partial.attrs["status"] == "incomplete: interrupted"
        assert len(partial.data) == len(before)
    else:
        assert rc == -signal.SIGKILL
        assert not hist.exists()  # nothing had the chance to write it
        assert json.loads((case_dir / "case.json").read_text())["status"] == "running"

    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert f"pitch_a0: complete, {n_steps} rows" in r.stdout
    assert "restart = 1" in (case_dir / "solver.cfg").read_text()
    log = (case_dir / "solver.log").read_text()
    m = re.search(r"restart from checkpoint.bin: phase unsteady, step (\d+)", log)
    assert m, log[-2000:]
    k = int(m.group(1))
    assert k % every == 0 and every <= k <= len(before)
    h = read_history(hist)
    assert h.complete and len(h.data) == n_steps
    np.testing.assert_array_equal(h.data["step"], np.arange(1, n_steps + 1))
    dt = np.diff(h.data["time"].to_numpy())
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)
    for col in ("time", "Cm", "CN", "CA", "res_final"):  # the steps before the checkpoint are kept
        np.testing.assert_array_equal(h.data[col].to_numpy()[:k], before[col].to_numpy()[:k], err_msg=col)
    assert np.isfinite(h.data["Cm"]).all()


def test_interrupted_sweep_starts_no_further_case_and_resumes(tmp_path, anf_tiny_mesh,
                                                                      solver_available):
    """Ctrl-C in a terminal (SIGINT to the whole foreground process group) during the first case of
    `fosc sweep`: it stops at once (exit 130) instead of going on with the queued cases; the same
    command again resumes the interrupted case from its checkpoint and runs the rest."""
    import signal

    from conftest import seed_study_mesh
    from fosc.history import read_history

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    cmd = [fosc_exe(), "sweep", "--case", _slow_smoke_spec(tmp_path), "--modes", "pitch,flap", "--alphas", "0", "--jobs", "1",
           "--study", str(st)]
    csv = st / "cases" / "pitch_a0" / "history.csv"
    with open(tmp_path / "err1", "w") as err:
        _, rc = _signal_after_rows(cmd, csv, 8, lambda p: os.killpg(p.pid, signal.SIGINT), subprocess.DEVNULL, err)
    assert rc == 130 and "error: interrupted" in (tmp_path / "err1").read_text()
    assert not (st / "cases" / "flap_a0").exists()  # the queued case was not started
    partial = read_history(st / "results" / "pitch_a0.h5")
    assert not partial.complete and 8 <= len(partial.data) < 24

    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "2 done, 0 skipped, 0 failed" in r.stdout
    assert "restart from checkpoint.bin: phase unsteady" in (st / "cases" / "pitch_a0" / "solver.log").read_text()
    for name in ("pitch_a0", "flap_a0"):
        h = read_history(st / "results" / f"{name}.h5")
        assert h.complete and len(h.data) == 24, name


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_a_signal_to_fosc_sweep_alone_stops_its_running_solver(tmp_path, anf_tiny_mesh, solver_available, sig):
    """SIGTERM (`kill <pid>`, a batch scheduler's limit) or SIGINT sent to the `fosc sweep` process
    alone, not to its process group: the solver a worker thread is running gets stopped too, so
    fosc ends at once with the case's partial history kept, instead of waiting at exit for the
    solver to finish its case (found 2026-12-24: `kill` of a medium LFD sweep left it running)."""
    import signal

    from conftest import seed_study_mesh
    from fosc.history import read_history

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    cmd = [fosc_exe(), "sweep", "--case", _slow_smoke_spec(tmp_path), "--modes", "pitch,flap", "--alphas", "0",
           "--jobs", "1", "--study", str(st)]
    csv = st / "cases" / "pitch_a0" / "history.csv"
    with open(tmp_path / "err", "w") as err:
        # to fosc alone: it must stop its solver itself
        proc, rc = _signal_after_rows(cmd, csv, 6, lambda p: p.send_signal(getattr(signal, sig)), subprocess.DEVNULL, err)
    _assert_nothing_left_running(proc)
    text = (tmp_path / "err").read_text()
    assert rc == (143 if sig == "SIGTERM" else 130), text
    assert ("terminated (SIGTERM)" if sig == "SIGTERM" else "error: interrupted") in text
    assert "Traceback" not in text
    partial = read_history(st / "results" / "pitch_a0.h5")
    assert not partial.complete and 6 <= len(partial.data) < 24
    assert not (st / "cases" / "flap_a0").exists()


def _long_lfd_start_spec(tmp_path: Path) -> Path:
    """The smoke spec with a steady start long enough to be interrupted (~400 iterations)."""
    from fosc.spec import resolve_case_path

    text = resolve_case_path("smoke").read_text()
    spec = tmp_path / "smoke-lfd.toml"
    spec.write_text(text.replace("steady_max_iter = 60\nsteady_tol = 1e-3",
                                 "steady_max_iter = 400\nsteady_tol = 1e-12\nsteady_force_tol = 0.0"))
    return spec


def test_sigterm_to_an_auto_sweep_in_its_lfd_start_stops_it_without_the_time_domain_fallback(
        tmp_path, anf_tiny_mesh, solver_available):
    """`fosc sweep --method auto` started as a script's background job (SIGINT ignored, inherited
    by its solvers), SIGTERM to fosc alone during the angle's LFD steady start: the solver stops,
    the LFD case says interrupted, and no mode is started in the time domain, as auto does after
    a failed start (found 2026-12-24 on the medium study: the start's solver ran on, since it
    ignored the SIGINT it was sent; killed, its exit was taken for a failed start and pitch was
    started in the time domain while fosc was terminating)."""
    import signal

    from conftest import seed_study_mesh

    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    cmd = [fosc_exe(), "sweep", "--case", str(_long_lfd_start_spec(tmp_path)), "--modes", "pitch,plunge",
           "--alphas", "0", "--method", "auto", "--jobs", "1", "--threads", "1", "--study", str(st)]
    case_dir = st / "cases" / "lfd_a0"
    with open(tmp_path / "err", "w") as err:
        proc, rc = _signal_after_rows(cmd, case_dir / "history.csv", 20, lambda p: p.send_signal(signal.SIGTERM),
                                      subprocess.DEVNULL, err, ignore_sigint=True)
    _assert_nothing_left_running(proc)
    text = (tmp_path / "err").read_text()
    assert rc == 143 and "terminated (SIGTERM)" in text and "Traceback" not in text, text
    assert json.loads((case_dir / "case.json").read_text())["status"] == "interrupted"
    assert "steady start failed" not in text and "time domain instead" not in text
    assert not (st / "cases" / "pitch_a0").exists() and not (st / "cases" / "plunge_a0").exists()


def test_interrupted_lfd_run_says_so_and_resumes(tmp_path, anf_tiny_mesh, solver_available):
    """`fosc run --method lfd` stopped by Ctrl-C in its steady start: exit 130, the LFD case says
    interrupted (not running), and the same command again resumes the steady start from its
    checkpoint and writes the record."""
    import signal
    import time

    from conftest import seed_study_mesh
    from fosc.history import read_history

    spec = _long_lfd_start_spec(tmp_path)
    st = tmp_path / "st"
    seed_study_mesh(st, anf_tiny_mesh)
    cmd = [fosc_exe(), "run", "--case", str(spec), "--mode", "pitch", "--alpha", "0", "--method", "lfd",
           "--threads", "1", "--study", str(st)]
    case_dir = st / "cases" / "lfd_a0"
    with open(tmp_path / "out1", "w") as out, open(tmp_path / "err1", "w") as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, start_new_session=True)
        try:
            deadline = time.monotonic() + 120
            while _rows(case_dir / "history.csv") < 20 and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.005)
            assert proc.poll() is None, "fosc run ended before it could be interrupted"
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
    assert rc == 130, (tmp_path / "err1").read_text()
    assert json.loads((case_dir / "case.json").read_text())["status"] == "interrupted"
    assert not (st / "results" / "pitch_a0.h5").exists()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "restart from checkpoint.bin: phase steady" in (case_dir / "solver.log").read_text()
    assert json.loads((case_dir / "case.json").read_text())["status"] == "complete"
    assert read_history(st / "results" / "pitch_a0.h5").attrs["method"] == "lfd"
