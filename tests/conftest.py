"""Shared fixtures: real meshes (gmsh, cached per test session) and real solver jobs."""
from __future__ import annotations

import math
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

import fosc.solver_adapters  # noqa: F401  (registers the solvers, as the CLI does)
from fosc.spec import apply_overrides, load_spec

# A test runner started in the background of a non-interactive shell (`make test &`, nohup) inherits
# SIGINT ignored, and so would every `fosc` the tests start: Python keeps an inherited SIG_IGN, so
# the Ctrl-C tests' SIGINT would be lost and the case run to its end. A handler (not SIG_IGN) here
# makes the children start with the default disposition, as they do under an interactive Ctrl-C.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def mesh_cache(tmp_path_factory) -> Path:
    """One study folder whose meshes/ all solver tests share (gmsh runs once per body/level)."""
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="session")
def solver_available() -> None:
    from fosc.solver_adapters.bundled import BundledAdapter

    ok, info = BundledAdapter().available()
    assert ok, f"the bundled solver must be built for these tests: {info}"


@pytest.fixture(scope="session")
def anf_tiny_mesh(mesh_cache):
    """The real gmsh mesh of the smoke spec (ANF, tiny level), built once per test session in
    the shared mesh cache; pass it as `mesh=` to fosc.case.run_case or seed a study with it."""
    from fosc.case import build_case_mesh
    from fosc.layout import Study

    return build_case_mesh(load_spec("smoke"), Study(mesh_cache))


def seed_study_mesh(study_dir: Path, mesh) -> Path:
    """Copy a cached mesh into STUDY/meshes/ so that `fosc` commands run in that study find it in
    their mesh cache (same hash) instead of running gmsh again."""
    dest = Path(study_dir) / "meshes" / mesh.directory.name
    if not dest.exists():
        shutil.copytree(mesh.directory, dest)
    return dest


def spec_with_settings(case: str = "smoke", **settings):
    """A packaged spec with some [solver.settings] changed (validated like a TOML file)."""
    from fosc.spec import validate_spec

    spec = load_spec(case)
    data = spec.to_dict()
    data["solver"]["settings"] = {**data["solver"]["settings"], **settings}
    return validate_spec(data, source=spec.source)


def real_job(case: str, mode: str, alpha_deg: float, study_dir: Path, mesh_root: Path, **overrides):
    """A CaseJob for a real solver run, built by the same code path as `fosc run`."""
    from fosc.case import build_case_mesh, make_job
    from fosc.layout import Study

    spec = apply_overrides(load_spec(case), mode=mode, alpha=alpha_deg, **overrides)
    mesh = build_case_mesh(spec, Study(mesh_root))
    return spec, make_job(spec, Study(study_dir), mesh)


def free_stream_state(job) -> np.ndarray:
    u = job.free_stream_velocity
    return np.array([job.flow.rho, *u, job.flow.p])


def deg(x: float) -> float:
    return math.radians(x)


def mesh_arrays(r) -> dict:
    """The SU2 arrays of a finished mesh (a fosc.mesh MeshResult), read back through gmsh from mesh.msh."""
    import gmsh

    from fosc.mesh import su2
    from fosc.mesh._gmsh import initialize

    owner = not gmsh.isInitialized()
    if owner:
        initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.open(str(r.msh))
        return su2.collect(gmsh)
    finally:
        gmsh.clear()
        if owner:
            gmsh.finalize()
