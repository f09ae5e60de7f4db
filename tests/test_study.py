"""fosc.study: the study directory, run_case and run_sweep, with a stand-in solver binary that
follows the bundled solver contract (docs/design.md) and a stand-in mesh (no gmsh, no C++)."""
from __future__ import annotations

import json
import math
import os
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from fosc import study as fstudy
from fosc.errors import FoscError, SolverError
from fosc.spec import apply_overrides, load_spec

FAKE_SOLVER = textwrap.dedent(r'''
    #!PYTHON
    """Stand-in for fosc-solver: reads the config and motion.csv, writes history.csv with a linear
    pitching moment, PROGRESS lines, checkpoints; FAKE_FAIL_AT=<step> diverges (exit 3) there."""
    import csv, math, os, sys
    if sys.argv[1:] == ["--version"]:
        print("fake-solver 1.0"); sys.exit(0)
    cfg = {}
    for line in open(sys.argv[1]):
        line = line.split("#", 1)[0].strip()
        if line:
            k, v = (s.strip() for s in line.split("=", 1))
            cfg[k] = v
    for key in ("mesh", "rho_inf", "p_inf", "u_inf", "w_inf", "ref_length", "unsteady", "restart"):
        if key not in cfg:
            print(f"error: missing key {key}"); sys.exit(2)
    V = math.hypot(float(cfg["u_inf"]), float(cfg["w_inf"]))
    a0 = math.atan2(float(cfg["w_inf"]), float(cfg["u_inf"]))
    L = float(cfg["ref_length"])
    fail_at = int(os.environ.get("FAKE_FAIL_AT", "-1"))
    header = "step,time,inner_iters,res_initial,res_final,CA,CY,CN,Cl,Cn,Cm\n"
    if cfg["unsteady"] == "0":
        n = int(cfg["steady_max_iter"])
        with open("history.csv", "w") as h:
            h.write(header)
            for i in range(1, n + 1):
                h.write(f"{i},0,1,1,{10.0**-i},0.3,0,{2*a0},0,0,{-0.5*a0}\n")
                print(f"PROGRESS {i} {n} {10.0**-i}", flush=True)
        sys.exit(0)
    rows = list(csv.DictReader(open(cfg["motion_file"])))
    n_steps = int(cfg["n_steps"])
    start = 1
    if cfg["restart"] == "1" and os.path.exists("checkpoint.bin"):
        start = int(open("checkpoint.bin").read()) + 1
        mode = "a"
    else:
        mode = "w"
    def alpha(r):
        wx = V * math.cos(a0) - float(r["vx"]); wz = V * math.sin(a0) - float(r["vz"])
        return math.atan2(wz, wx) + float(r["theta"])
    with open("history.csv", mode) as h:
        if mode == "w":
            h.write(header)
        for n in range(start, n_steps + 1):
            if n == fail_at:
                print(f"error: diverged at step {n} (residual NaN)", flush=True); sys.exit(3)
            r, rp = rows[n], rows[n - 1]
            t, dt = float(r["time"]), float(r["time"]) - float(rp["time"])
            a, ad = alpha(r), (alpha(r) - alpha(rp)) / dt
            q = float(r["theta_dot"])
            cm = -16.5 * (a - a0) - 100.0 * q * L / (2 * V) - 50.0 * ad * L / (2 * V)
            h.write(f"{n},{t!r},3,1e-2,1e-5,0.3,0,{2*a},0,0,{cm!r}\n"); h.flush()
            print(f"PROGRESS {n} {n_steps} 1e-5", flush=True)
            if n % int(cfg.get("checkpoint_every", "50")) == 0:
                open("checkpoint.bin", "w").write(str(n))
    open("checkpoint.bin", "w").write(str(n_steps))
    open("solution.bin", "w").write("x")
''').lstrip().replace("#!PYTHON", "#!" + sys.executable)


@dataclass
class FakeMesh:
    su2: Path
    msh: Path
    hash: str = "0123456789ab"
    n_cells: int = 10
    stats: dict = field(default_factory=dict)
    markers: list = field(default_factory=lambda: ["farfield", "outflow", "symmetry", "wall"])
    symmetry_factor: float = 2.0
    span: float | None = None
    directory: Path | None = None
    cached: bool = True


@pytest.fixture()
def fake_solver(tmp_path, monkeypatch):
    exe = tmp_path / "bin" / "fosc-solver"
    exe.parent.mkdir()
    exe.write_text(FAKE_SOLVER)
    exe.chmod(0o755)
    monkeypatch.setenv("FOSC_SOLVER_BIN", str(exe))
    monkeypatch.delenv("FAKE_FAIL_AT", raising=False)
    calls = []

    def fake_mesh(spec, study, progress=None, force=False):
        calls.append(spec.mesh.level)
        d = study.meshes / f"{spec.body.kind}-{spec.mesh.level}-0123456789ab"
        d.mkdir(parents=True, exist_ok=True)
        (d / "mesh.su2").write_text("NDIME= 3\n")
        return FakeMesh(su2=d / "mesh.su2", msh=d / "mesh.msh", directory=d)

    monkeypatch.setattr(fstudy, "build_case_mesh", fake_mesh)
    return calls


@pytest.fixture()
def smoke():
    return apply_overrides(load_spec("smoke"), cycles=3, steps_per_cycle=16, level="tiny")


def test_case_names():
    assert fstudy.case_name("pitch", 45) == "pitch_a45"
    assert fstudy.case_name("steady", -5.0) == "steady_a-5"
    assert fstudy.case_name("plunge", 7.5) == "plunge_a7.5"


def test_study_layout(tmp_path):
    s = fstudy.Study(tmp_path / "st")
    assert s.history_path("pitch_a0") == tmp_path / "st" / "results" / "pitch_a0.h5"
    assert s.case_dir("pitch_a0") == tmp_path / "st" / "cases" / "pitch_a0"
    assert s.contains(s.history_path("x")) and not s.contains(tmp_path / "elsewhere")
    assert not (tmp_path / "st").exists()  # a Study object writes nothing


def test_parse_list():
    assert fstudy.parse_list("0,10, 20") == [0.0, 10.0, 20.0]
    assert fstudy.parse_list("0:20:10") == [0.0, 10.0, 20.0]
    assert fstudy.parse_list("pitch,flap", str) == ["pitch", "flap"]
    with pytest.raises(FoscError, match="--alphas"):
        fstudy.parse_list("0,ten")


def test_run_case_writes_history_with_provenance(tmp_path, fake_solver, smoke):
    from fosc.history import read_history

    out = fstudy.run_case(smoke, "pitch", 10.0, tmp_path / "st")
    assert out.status == "done" and out.history == tmp_path / "st" / "results" / "pitch_a10.h5"
    h = read_history(out.history)
    assert h.complete and h.attrs["status"] == "complete"
    for key in ("case", "mode", "alpha0", "amplitude", "omega", "frequency_hz", "reduced_frequency",
                "velocity", "reference_length", "reference_area", "moment_reference", "cycles",
                "steps_per_cycle", "transient_cycles", "solver", "solver_version", "fosc_version",
                "mesh_hash", "case_spec", "started", "finished", "source"):
        assert key in h.attrs, key
    assert h.attrs["solver_version"] == "fake-solver 1.0" and h.attrs["mesh_hash"] == "0123456789ab"
    assert h.attrs["alpha0"] == pytest.approx(math.radians(10.0))
    assert json.loads(h.attrs["case_spec"])["motion"]["alpha_deg"] == 10.0
    assert len(h.data) == 3 * 16
    # the motion signals come from fosc.motion at the history times
    t = h.data["time"].to_numpy()
    A, w = math.radians(1.0), h.attrs["omega"]
    assert np.allclose(h.data["theta"], A * np.sin(w * t))
    assert np.allclose(h.data["alpha"], math.radians(10) + A * np.sin(w * t))
    assert np.allclose(h.data["q"], A * w * np.cos(w * t))
    case_json = json.loads((tmp_path / "st" / "cases" / "pitch_a10" / "case.json").read_text())
    assert case_json["status"] == "complete" and case_json["mesh"]["hash"] == "0123456789ab"
    # everything is inside the study
    assert {p.name for p in (tmp_path / "st").iterdir()} <= {"meshes", "cases", "results", "report"}


def test_run_case_fit_recovers_the_fake_derivatives(tmp_path, fake_solver, smoke):
    fit_mod = pytest.importorskip("fosc.fit")
    from fosc.history import read_history

    spec = apply_overrides(smoke, steps_per_cycle=200)
    out = fstudy.run_case(spec, "pitch", 0.0, tmp_path / "st")
    fit = fit_mod.fit_case(read_history(out.history))
    assert fit.coefficients["Cm_alpha"] == pytest.approx(-16.5, rel=2e-2)
    assert fit.coefficients["damping_sum"] == pytest.approx(-150.0, rel=5e-2)


def test_completed_case_is_skipped_unless_forced(tmp_path, fake_solver, smoke):
    first = fstudy.run_case(smoke, "plunge", 0.0, tmp_path / "st")
    stamp = first.history.stat().st_mtime_ns
    again = fstudy.run_case(smoke, "plunge", 0.0, tmp_path / "st")
    assert again.status == "skipped" and first.history.stat().st_mtime_ns == stamp
    forced = fstudy.run_case(smoke, "plunge", 0.0, tmp_path / "st", force=True)
    assert forced.status == "done"


def test_steady_history_is_per_iteration(tmp_path, fake_solver, smoke):
    from fosc.history import read_history

    out = fstudy.run_case(smoke, "steady", 5.0, tmp_path / "st")
    h = read_history(out.history)
    n = smoke.solver.settings["steady_max_iter"]
    assert out.name == "steady_a5" and len(h.data) == n
    assert np.allclose(h.data["time"], np.arange(1, n + 1))
    assert np.allclose(h.data["alpha"], math.radians(5.0)) and np.allclose(h.data["theta"], 0.0)


def test_failed_case_keeps_partial_history_and_resumes(tmp_path, fake_solver, smoke, monkeypatch):
    from fosc.history import read_history

    monkeypatch.setenv("FAKE_FAIL_AT", "40")
    with pytest.raises(SolverError) as info:
        fstudy.run_case(smoke, "flap", 20.0, tmp_path / "st")
    assert info.value.exit_code == 3 and "diverged" in info.value.message
    path = tmp_path / "st" / "results" / "flap_a20.h5"
    h = read_history(path)
    assert not h.complete and h.attrs["status"].startswith("incomplete: ")
    assert len(h.data) == 39
    case_dir = tmp_path / "st" / "cases" / "flap_a20"
    assert (case_dir / "checkpoint.bin").exists() and (case_dir / "solver.log").exists()
    # same command again: the bundled adapter restarts from the checkpoint (step 36)
    monkeypatch.delenv("FAKE_FAIL_AT")
    out = fstudy.run_case(smoke, "flap", 20.0, tmp_path / "st")
    h = read_history(out.history)
    assert h.complete and len(h.data) == 48
    assert np.allclose(np.diff(h.data["time"]), h.data["time"].iloc[0])  # no duplicated or missing step
    assert "restart = 1" in (case_dir / "solver.cfg").read_text()


def test_bad_input_fails_before_any_write(tmp_path, fake_solver, smoke):
    st = tmp_path / "st"
    for kw in (dict(mode="roll", alpha0_deg=0.0), dict(mode="pitch", alpha0_deg=95.0)):
        with pytest.raises(FoscError) as info:
            fstudy.run_case(smoke, study_dir=st, **kw)
        assert info.value.exit_code == 2
    assert not st.exists() and fake_solver == []


def test_sweep_runs_every_case_and_reports_failures(tmp_path, fake_solver, smoke, monkeypatch):
    from fosc.history import read_history

    st = tmp_path / "st"
    # fail exactly one case: the fake diverges when the motion file has a plunge at 10 deg
    real_run = fstudy.run_case

    def run_case(spec, mode, alpha, *a, **kw):
        if (mode, alpha) == ("plunge", 10.0):
            raise SolverError("case plunge_a10: diverged", "lower the CFL")
        return real_run(spec, mode, alpha, *a, **kw)

    monkeypatch.setattr(fstudy, "run_case", run_case)
    res = fstudy.run_sweep(smoke, [0.0, 10.0], ["pitch", "plunge"], jobs=2, study_dir=st, show_progress=False)
    assert [o.name for o in res.outcomes] == ["pitch_a0", "plunge_a0", "pitch_a10", "plunge_a10"]
    assert [o.status for o in res.outcomes] == ["done", "done", "done", "failed"]
    assert len(fake_solver) == 1  # one mesh for the whole sweep
    assert all(read_history(o.history).complete for o in res.done)
    monkeypatch.setattr(fstudy, "run_case", real_run)
    again = fstudy.run_sweep(smoke, [0.0, 10.0], ["pitch", "plunge"], jobs=2, study_dir=st, show_progress=False)
    assert [o.status for o in again.outcomes] == ["skipped", "skipped", "skipped", "done"]


def test_sweep_validates_every_case_first(tmp_path, fake_solver, smoke):
    with pytest.raises(FoscError, match="alpha_deg"):
        fstudy.run_sweep(smoke, [0.0, 95.0], ["pitch"], study_dir=tmp_path / "st", show_progress=False)
    assert not (tmp_path / "st").exists()


def test_threads_split_between_jobs():
    cores = os.cpu_count() or 1
    assert fstudy.default_threads(1) == cores
    assert fstudy.default_threads(cores * 2) == 1


def test_results_dir_of(tmp_path):
    (tmp_path / "st" / "results").mkdir(parents=True)
    assert fstudy.results_dir_of(tmp_path / "st") == tmp_path / "st" / "results"
    assert fstudy.results_dir_of(tmp_path / "st" / "results") == tmp_path / "st" / "results"
    with pytest.raises(FoscError):
        fstudy.results_dir_of(tmp_path / "nothing")
