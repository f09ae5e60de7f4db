"""Shared fixtures: real meshes (gmsh, cached per test session) and real solver jobs."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fosc.spec import apply_overrides, load_spec


@pytest.fixture(scope="session")
def mesh_cache(tmp_path_factory) -> Path:
    """One study folder whose meshes/ all solver tests share (gmsh runs once per body/level)."""
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="session")
def solver_available() -> None:
    from fosc.solver_adapters.bundled import BundledAdapter

    ok, info = BundledAdapter().available()
    assert ok, f"the bundled solver must be built for these tests: {info}"


def real_job(case: str, mode: str, alpha_deg: float, study_dir: Path, mesh_root: Path, **overrides):
    """A CaseJob for a real solver run, built by the same code path as `fosc run`."""
    from fosc.study import Study, build_case_mesh, make_job

    spec = apply_overrides(load_spec(case), mode=mode, alpha=alpha_deg, **overrides)
    mesh = build_case_mesh(spec, Study(mesh_root))
    return spec, make_job(spec, Study(study_dir), mesh)


def free_stream_state(job) -> np.ndarray:
    u = job.free_stream_velocity
    return np.array([job.flow.rho, *u, job.flow.p])


def deg(x: float) -> float:
    return math.radians(x)
