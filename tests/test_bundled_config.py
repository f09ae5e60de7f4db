"""The bundled solver's config contract: BundledSettings is the one source of the tunable keys;
solver.cfg carries every key, and fosc-solver (which has no defaults) rejects one that lacks any."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from conftest import real_job
from fosc.solver_adapters import get_adapter
from fosc.solver_adapters.bundled import BundledSettings, config_keys_markdown, solver_binary

REPO = Path(__file__).resolve().parent.parent


def _config_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


@pytest.fixture(scope="module")
def rendered_case(tmp_path_factory, mesh_cache):
    """A rendered pitching case (the plate, tiny mesh): its directory and solver.cfg text."""
    _, job = real_job("plate", "pitch", 0.0, tmp_path_factory.mktemp("cfg"), mesh_cache, level="tiny",
                      cycles=2, steps_per_cycle=8)
    get_adapter("bundled").prepare(job)
    return job.case_dir, (job.case_dir / "solver.cfg").read_text()


def test_every_settings_field_is_written_to_solver_cfg(rendered_case):
    _, text = rendered_case
    keys = [ln.split("=", 1)[0].strip() for ln in _config_lines(text)]
    assert len(keys) == len(set(keys)), "a key is written twice"
    defaults = BundledSettings().for_case("euler")
    for name in BundledSettings.model_fields:
        assert f"{name} = {getattr(defaults, name)}" in text.splitlines(), f"{name} is not rendered with its value"


def test_settings_values_reach_solver_cfg(tmp_path, mesh_cache):
    _, job = real_job("plate", "steady", 0.0, tmp_path, mesh_cache, level="tiny")
    job.solver_settings = {**job.solver_settings, "limiter_freeze_inner": 7, "flux": "roe", "gmres_cfl_max": 250.0}
    get_adapter("bundled").prepare(job)
    lines = (job.case_dir / "solver.cfg").read_text().splitlines()
    for line in ("limiter_freeze_inner = 7", "flux = roe", "gmres_cfl_max = 250.0"):
        assert line in lines


@pytest.mark.parametrize("case, model, setting, expected", [
    ("plate", "euler", None, "lusgs"),
    ("flatplate-laminar", "laminar", None, "gmres"),
    ("flatplate-laminar", "laminar", "lusgs", "lusgs"),
    ("plate", "euler", "gmres", "gmres"),
])
def test_implicit_method_follows_the_flow_model_unless_set(tmp_path, mesh_cache, case, model, setting, expected):
    """linear_solver = auto (the default) renders Newton-GMRES for a viscous model and LU-SGS for
    Euler; an explicit value in [solver.settings] is kept."""
    _, job = real_job(case, "steady", 0.0, tmp_path, mesh_cache, level="tiny")
    assert job.flow.model == model
    settings = {k: v for k, v in job.solver_settings.items() if k != "linear_solver"}
    job.solver_settings = settings if setting is None else {**settings, "linear_solver": setting}
    get_adapter("bundled").prepare(job)
    lines = (job.case_dir / "solver.cfg").read_text().splitlines()
    assert f"model = {model}" in lines
    assert f"linear_solver = {expected}" in lines


@pytest.mark.parametrize("lfd, setting, expected", [
    (True, None, "newton"), (False, None, "lusgs"), (True, "lusgs", "lusgs"), (False, "newton", "newton")])
def test_steady_start_is_newton_for_the_lfd_state_unless_set(tmp_path, mesh_cache, lfd, setting, expected):
    """steady_solver = auto (the default) renders the LU-SGS-then-Newton start for the steady state
    an LFD run linearises about, and LU-SGS for every other case; an explicit value is kept."""
    import math

    from fosc import lfd as lfd_mod
    from fosc.motion import Kinematics

    _, job = real_job("plate", "steady", 0.0, tmp_path, mesh_cache, level="tiny")
    settings = {k: v for k, v in job.solver_settings.items() if k != "steady_solver"}
    job.solver_settings = settings if setting is None else {**settings, "steady_solver": setting}
    if lfd:
        kin = Kinematics.for_mode("pitch", 0.0, math.radians(0.5), 50.0, job.flow.velocity)
        job.lfd_modes = lfd_mod.lfd_modes_table({"pitch": kin})
    get_adapter("bundled").prepare(job)
    assert f"steady_solver = {expected}" in (job.case_dir / "solver.cfg").read_text().splitlines()


def test_euler_config_unchanged_by_the_auto_default(tmp_path, mesh_cache):
    """An Euler case renders byte for byte the config of the former default (linear_solver = lusgs)."""
    texts = []
    for name, extra in (("auto", {}), ("lusgs", {"linear_solver": "lusgs"})):
        _, job = real_job("plate", "pitch", 0.0, tmp_path / name, mesh_cache, level="tiny", cycles=2,
                          steps_per_cycle=8)
        job.solver_settings = {**job.solver_settings, **extra}
        get_adapter("bundled").prepare(job)
        texts.append((job.case_dir / "solver.cfg").read_text().replace(str(tmp_path / name), "STUDY"))
    assert texts[0] == texts[1]


@pytest.mark.usefixtures("solver_available")
def test_solver_rejects_a_config_lacking_any_key(rendered_case, tmp_path):
    """Dropping any one line of a rendered config: exit 2 and the message names that key."""
    _, text = rendered_case
    lines = _config_lines(text)
    for i, line in enumerate(lines):
        key = line.split("=", 1)[0].strip()
        cfg = tmp_path / "solver.cfg"
        cfg.write_text("\n".join(lines[:i] + lines[i + 1:]) + "\n")
        out = subprocess.run([str(solver_binary()), str(cfg)], cwd=tmp_path, capture_output=True, text=True,
                             timeout=60)
        assert out.returncode == 2, f"without {key}: exit {out.returncode}"
        assert f"'{key}'" in out.stderr, f"without {key}: {out.stderr.strip()}"
        assert len(out.stderr.strip().splitlines()) == 1


def test_settings_reject_an_inverted_cfl_range():
    with pytest.raises(ValueError, match="cfl_max"):
        BundledSettings(cfl_min=50.0, cfl_max=10.0)


def test_settings_reject_more_deflation_vectors_than_a_gmres_cycle_holds():
    """GMRES-DR keeps at most lfd_restart - 2 harmonic Ritz vectors; 0 (LGMRES) is always allowed."""
    with pytest.raises(ValueError, match="lfd_deflate"):
        BundledSettings(lfd_restart=30, lfd_deflate=29)
    assert BundledSettings(lfd_restart=30, lfd_deflate=28).lfd_deflate == 28
    assert BundledSettings(lfd_restart=10, lfd_deflate=0).lfd_deflate == 0


def test_docs_list_every_settings_key_with_its_default():
    """docs/solver.md carries the generated table (regenerate: config_keys_markdown())."""
    assert config_keys_markdown() in (REPO / "docs" / "solver.md").read_text()


def test_a_run_resumes_whatever_its_checkpoint_cadence_but_not_with_other_physics(rendered_case):
    """What a resume compares: not the thread count nor when checkpoints are written (a restart
    from any checkpoint is bit-for-bit), so a run rendered before checkpoint_seconds existed, or
    re-run with another cadence, continues; any other key changes the run and starts it afresh."""
    from fosc.solver_adapters.bundled import _resumable

    _, text = rendered_case
    older = "\n".join(ln for ln in text.splitlines() if not ln.startswith("checkpoint_seconds"))
    assert _resumable(older, text)
    assert _resumable(text.replace("checkpoint_every = ", "checkpoint_every = 1"), text)
    assert not _resumable(text.replace("cfl_inner = ", "cfl_inner = 1"), text)
