"""The `fosc` command line: help, exit codes, messages on stderr, nothing written on bad input."""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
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


def toml_dump(data: dict) -> str:
    """Minimal TOML writer for the test specs (tables of scalars, lists and sub-tables)."""
    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    out = []

    def table(prefix, d):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        if prefix:
            out.append(f"[{prefix}]")
        out.extend(f"{k} = {val(v)}" for k, v in scalars.items() if v is not None)
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", data)
    return "\n".join(out) + "\n"


def spec_file(tmp_path, edit) -> Path:
    data = tomllib.loads((cases_dir() / "smoke.toml").read_text())
    edit(data)
    path = tmp_path / "case.toml"
    path.write_text(toml_dump(data))
    return path


def test_issue2_help_lists_every_command():
    r = fosc("--help")
    assert r.returncode == 0, r.stderr
    for cmd in COMMANDS:
        assert f" {cmd} " in r.stdout or f" {cmd}\n" in r.stdout, cmd
    for cmd in COMMANDS:
        sub = invoke(cmd, "--help")
        assert sub.returncode == 0, (cmd, sub.stderr)
        assert "--study" in sub.stdout and "--case" in sub.stdout, cmd


def test_mode_and_solver_choices_come_from_the_registries():
    from fosc.motion import MODES
    from fosc.solver_adapters import REGISTRY

    out = CliRunner().invoke(app, ["run", "--help"]).output
    assert "|".join(MODES) in out
    assert "|".join(REGISTRY) in out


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
def test_issue2_bad_input_exits_2_and_leaves_the_study_alone(study, args, field):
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
def test_issue2_bad_case_spec_exits_2_with_the_field_name(tmp_path, study, edit, field):
    case = spec_file(tmp_path, edit)
    before = snapshot(study)
    for cmd in (["run", "--mode", "pitch"], ["sweep"], ["mesh"]):
        r = invoke(*cmd, "--case", case, "--study", study)
        assert r.returncode == 2, (cmd, r.stdout, r.stderr)
        assert r.stderr.startswith("error: ") and field in r.stderr and "hint: " in r.stderr
    assert snapshot(study) == before


def test_issue2_console_script_bad_input_exits_2(study):
    """The installed `fosc` script itself: exit code 2, message and hint on stderr only."""
    before = snapshot(study)
    r = fosc("run", "--alpha", "95", "--study", study)
    assert r.returncode == 2
    assert r.stderr.startswith("error: ") and "alpha_deg" in r.stderr and "90" in r.stderr
    assert "hint: " in r.stderr and "error" not in r.stdout
    r = fosc("run", "--mode", "roll", "--study", study)
    assert r.returncode == 2 and "mode" in r.stderr
    assert snapshot(study) == before


def test_issue2_separate_without_results_exits_2(tmp_path):
    r = invoke("separate", tmp_path / "nothing")
    assert r.returncode == 2 and "error: " in r.stderr


def test_issue2_import_missing_file_exits_2(study):
    before = snapshot(study)
    r = invoke("import", study / "nope.csv", "--mode", "pitch", "--alpha", "0", "--study", study)
    assert r.returncode == 2 and "nope.csv" in r.stderr
    assert snapshot(study) == before


def test_doctor_lists_solvers():
    from fosc.solver_adapters import REGISTRY

    r = invoke("doctor")
    assert r.returncode == 0, r.stderr
    for name in REGISTRY:
        assert name in r.stdout
    assert "gmsh" in r.stdout


def test_run_and_separate_with_a_stand_in_solver(tmp_path, monkeypatch):
    """Wiring of `fosc run` -> history -> `fosc separate`, no gmsh and no C++ (see test_study)."""
    from test_study import FAKE_SOLVER, FakeMesh  # the same stand-ins (tests/ is on sys.path)
    from fosc import study as fstudy

    exe = tmp_path / "fosc-solver"
    exe.write_text(FAKE_SOLVER)
    exe.chmod(0o755)
    monkeypatch.setenv("FOSC_SOLVER_BIN", str(exe))

    def fake_mesh(spec, st, progress=None, force=False):
        d = st.meshes / "anf-tiny-0123456789ab"
        d.mkdir(parents=True, exist_ok=True)
        return FakeMesh(su2=d / "mesh.su2", msh=d / "mesh.msh", directory=d)

    monkeypatch.setattr(fstudy, "build_case_mesh", fake_mesh)
    st = tmp_path / "st"
    runner = CliRunner()
    for mode in ("pitch", "plunge", "flap"):
        r = runner.invoke(app, ["run", "--case", "smoke", "--mode", mode, "--alpha", "0",
                                "--steps-per-cycle", "32", "--cycles", "3", "--study", str(st)])
        assert r.exit_code == 0, r.output
        assert (st / "results" / f"{mode}_a0.h5").exists()
    r = runner.invoke(app, ["run", "--case", "smoke", "--mode", "pitch", "--alpha", "0",
                            "--steps-per-cycle", "32", "--cycles", "3", "--study", str(st)])
    assert r.exit_code == 0 and "skipped" in r.stdout
    pytest.importorskip("fosc.separate")
    r = runner.invoke(app, ["separate", str(st)])
    assert r.exit_code == 0, r.output
    assert (st / "results" / "derivatives.csv").exists()
