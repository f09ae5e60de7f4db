"""The zero-pressure-gradient flat plate (fosc/mesh/flatplate.py) on real gmsh, its case specs,
and the flow model in the spec, the command line and the results."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fosc.errors import FoscError
from fosc.mesh import MeshInputError, build_mesh, flatplate, quality, su2
from conftest import mesh_arrays
from fosc.spec import apply_overrides, load_spec

RE_LAMINAR = 5.0e4  # cases/flatplate-laminar.toml [1/m]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return tmp_path_factory.mktemp("flatplate")


@pytest.fixture(scope="module")
def tiny(study):
    bl = {"first_cell_height": 2e-4, "regime": "laminar", "reynolds_length": 0.2, "reynolds_per_m": RE_LAMINAR}
    r = build_mesh("flatplate", {}, "tiny", study, boundary_layer=bl)
    return r, mesh_arrays(r)


def _faces(data: dict, marker: str):
    """Centres, unit normals and areas of a marker's faces."""
    xyz = data["xyz"]
    out = []
    for conn in data["markers"][marker].values():
        p = xyz[conn]
        a = 0.5 * np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]) if conn.shape[1] == 4 else \
            0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        out.append((p.mean(1), a / np.linalg.norm(a, axis=1)[:, None], np.linalg.norm(a, axis=1)))
    return [np.concatenate(x) for x in zip(*out)]


def test_flatplate_grid_is_closed_conforming_hexahedra(tiny):
    r, data = tiny
    assert set(data["cells"]) == {12}  # hexahedra only (structured)
    nx, nz = flatplate.LEVEL_POINTS["tiny"]
    assert r.n_cells == (nx - 1) * (nz - 1)
    assert min(su2.cell_volumes(12, data["cells"][12], data["xyz"])) > 0
    assert quality.closure(data) < 1e-12  # every cell's face-area vectors sum to zero
    assert quality.face_matching(data) == {"over_used": 0, "unpaired_interior": 0, "boundary_not_on_cell": 0}
    # the domain: (0.33 + 2) x 1 x span
    assert r.stats["total_volume"] == pytest.approx(2.33 * 1.0 * 0.05, rel=1e-12)


def test_flatplate_markers_are_plate_wall_symmetry_far_field_and_exit(tiny):
    r, data = tiny
    assert sorted(r.markers) == ["farfield", "outflow", "symmetry", "wall"]
    c, n, a = _faces(data, "wall")
    assert np.all(np.abs(c[:, 2]) < 1e-12) and c[:, 0].min() > 0 and c[:, 0].max() < 2
    assert a.sum() == pytest.approx(2.0 * 0.05, rel=1e-12)  # the whole plate, x = 0..2
    c, n, a = _faces(data, "symmetry")
    ground = np.abs(c[:, 2]) < 1e-12
    assert np.all(c[ground, 0] < 0) and a[ground].sum() == pytest.approx(0.33 * 0.05, rel=1e-12)
    assert a[~ground].sum() == pytest.approx(2 * 2.33 * 1.0, rel=1e-12)  # the two y faces
    c, n, a = _faces(data, "farfield")
    inflow, top = (np.abs(c[:, 0] + 0.33) < 1e-12), (np.abs(c[:, 2] - 1) < 1e-12)
    assert np.all(inflow | top)
    assert [a[s].sum() for s in (inflow, top)] == pytest.approx([0.05, 2.33 * 0.05], rel=1e-12)
    c, n, a = _faces(data, "outflow")  # the exit plane
    assert np.all(np.abs(c[:, 0] - 2) < 1e-12) and a.sum() == pytest.approx(0.05, rel=1e-12)


def test_flatplate_first_cell_has_the_asked_height(tiny, study):
    r, data = tiny
    meta = json.loads((r.directory / "mesh.json").read_text())
    bl = meta["boundary_layer"]
    assert meta["kind"] == "rans"
    assert bl["measured"]["min"] == pytest.approx(2e-4, rel=1e-9)
    assert bl["measured"]["max"] == pytest.approx(2e-4, rel=1e-9)
    # the y+ estimate: Blasius cf at Re_x = 0.2 * 5e4, y+ = h sqrt(cf/2) Re_unit
    assert bl["correlation"].startswith("Blasius")
    assert bl["y_plus_estimate"] == pytest.approx(2e-4 * RE_LAMINAR * math.sqrt(0.332 / math.sqrt(1e4)), rel=1e-3)
    g = bl["grid"]
    assert (g["nx"], g["nz"]) == (35, 25) and g["n_upstream"] + g["n_plate"] == 34
    assert "layers" not in bl and "total_thickness" not in bl  # prism-layer entries do not apply
    # from a target y+ (turbulent estimate, the SA case's way): h = y+ / (Re sqrt(cf/2))
    sa = build_mesh("flatplate", {}, "tiny", study,
                    boundary_layer={"y_plus": 1.0, "reynolds_length": 0.97, "reynolds_per_m": 5e6})
    sb = json.loads((sa.directory / "mesh.json").read_text())["boundary_layer"]
    cf = (2 * math.log10(0.97 * 5e6) - 0.65) ** -2.3
    assert sb["first_cell_height"] == pytest.approx(1.0 / (5e6 * math.sqrt(cf / 2)), rel=1e-12)
    assert sb["measured"]["median"] == pytest.approx(sb["first_cell_height"], rel=1e-9)
    assert sb["y_plus_estimate"] == pytest.approx(1.0, rel=1e-12)


def test_flatplate_grid_is_clustered_at_the_leading_edge(tiny):
    r, data = tiny
    c, n, a = _faces(data, "wall")
    dx = a / 0.05
    order = np.argsort(c[:, 0])
    assert dx[order][0] == pytest.approx(flatplate.LEVEL_SPACING["tiny"] * 1e-3, rel=1e-6)
    assert np.all(np.diff(dx[order]) > 0)  # growing away from the edge


@pytest.mark.parametrize("level", ["coarse", "medium"])
def test_flatplate_levels_follow_the_tmr_family(level):
    g = flatplate.grid(flatplate.Params(), level, 5e-6)
    assert (g["nx"], g["nz"]) == flatplate.LEVEL_POINTS[level]
    h = g["first_cell_height"] * g["growth_normal"] ** np.arange(g["nz"] - 1)
    assert h.sum() == pytest.approx(1.0, rel=1e-10)


@pytest.mark.parametrize("bl, text", [
    (None, "boundary-layer grid only"),
    ({"first_cell_height": 2e-4, "layers": 10}, "not used by the flatplate grid"),
    ({"first_cell_height": 0.1}, "not below the uniform size"),
])
def test_flatplate_bad_grid_input_is_an_input_error(study, bl, text):
    bl = None if bl is None else {**bl, "reynolds_per_m": RE_LAMINAR}
    with pytest.raises(MeshInputError, match=text):
        build_mesh("flatplate", {}, "tiny", study, boundary_layer=bl)


# --- case specs and the flow model -------------------------------------------------------------
def test_flatplate_case_specs_have_the_verification_conditions():
    lam = load_spec("flatplate-laminar")
    f = lam.flow_state()
    assert f.model == "laminar" and f.mach == 0.2
    assert f.reynolds_per_m == pytest.approx(RE_LAMINAR, rel=1e-12)
    assert 2.0 * f.reynolds_per_m == pytest.approx(1e5)  # Re_x up to 1e5 at the plate's end
    # the exit plane is a characteristic far field: the solver's `outflow` imposes no pressure
    assert lam.boundary_conditions(["wall", "symmetry", "farfield", "outflow"])["outflow"] == "farfield"
    sa = load_spec("flatplate-sa")
    f = sa.flow_state()
    assert f.model == "sa" and f.mach == 0.2 and f.T == 300.0
    assert f.reynolds_per_m == pytest.approx(5e6, rel=1e-12)  # TMR: Re 5 million per unit length
    assert f.rho * f.velocity / f.viscosity == pytest.approx(5e6, rel=1e-12)


def test_flow_model_defaults_to_euler_and_is_overridden():
    spec = load_spec("plate")
    assert spec.flow.model == "euler" and spec.flow_state().model == "euler"
    assert apply_overrides(spec, model="sa").flow_state().model == "sa"
    with pytest.raises(FoscError, match="flow.model"):
        apply_overrides(spec, model="kepsilon")


@pytest.mark.parametrize("over", [{"mode": "pitch"}, {"mode": "flap"}])
def test_flatplate_oscillating_mode_is_an_input_error(over):
    with pytest.raises(FoscError, match="steady problem only"):
        apply_overrides(load_spec("flatplate-laminar"), **over)


def test_reynolds_number_needs_temperature_without_pressure():
    data = load_spec("flatplate-sa").to_dict()
    data["flow"]["pressure"] = 1e5
    from fosc.spec.load import validate_spec
    with pytest.raises(FoscError, match="reynolds_per_m goes with temperature only"):
        validate_spec(data)


# --- the command line ----------------------------------------------------------------------------
def _invoke(*args):
    from typer.testing import CliRunner

    from fosc.cli.app import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _snapshot(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*")) if root.exists() else []


def test_model_option_offers_the_flow_models():
    from fosc.names import FLOW_MODELS

    for cmd in ("run", "sweep"):
        assert "|".join(FLOW_MODELS) in _invoke(cmd, "--help").output


@pytest.mark.parametrize("args, text", [
    (["run", "--case", "flatplate-laminar", "--mode", "pitch"], "steady problem only"),
    (["sweep", "--case", "flatplate-sa", "--modes", "steady,plunge"], "steady problem only"),
    (["run", "--model", "kepsilon"], "model"),
])
def test_bad_flow_model_use_exits_2_and_writes_nothing(tmp_path, args, text):
    st = tmp_path / "st"
    r = _invoke(*args, "--study", st)
    assert r.exit_code == 2, r.output
    assert text in r.stderr and "Traceback" not in r.stderr
    assert _snapshot(st) == []


def test_complete_result_of_another_flow_model_is_not_reused(tmp_path):
    """An Euler history in the study does not stand for the laminar case of the same name."""
    import pandas as pd

    from fosc.history import write_history

    st = tmp_path / "st"
    path = st / "results" / "steady_a0.h5"
    path.parent.mkdir(parents=True)
    write_history(path, pd.DataFrame({"time": [0.0, 1.0], "Cm": [0.0, 0.0]}),
                  {"case": "steady_a0", "mode": "steady"}, complete=True, status="complete")  # no flow_model: an old Euler result
    before = path.read_bytes()
    r = _invoke("run", "--case", "smoke", "--mode", "steady", "--alpha", "0", "--model", "laminar", "--study", st)
    assert r.exit_code == 2, r.output
    assert "holds a complete euler result; this case asks for the laminar model" in r.stderr
    assert path.read_bytes() == before


# --- the viscous solver on the tiny plate ---------------------------------------------------------
@pytest.mark.slow
def test_tiny_laminar_plate_has_the_blasius_skin_friction(tmp_path, solver_available):
    """`fosc run --model laminar` on the tiny plate (35 x 25 points, 816 cells, ~50 Newton-GMRES
    iterations): cf sqrt(Re_x) within 2 % of Blasius' 0.664 (White, Viscous Fluid Flow, Table 4-1)
    over Re_x = 1e4 .. 8e4 (measured: -1.4 % .. -0.8 %; the last face before the exit is outside).
    Also the provenance: the flow model in the history, case.json and solver.cfg."""
    from fosc.history import read_history
    from fosc.solver_adapters.bundled import read_surface
    from fosc.verification import blasius, plate_skin_friction

    st = tmp_path / "st"
    r = _invoke("run", "--case", "flatplate-laminar", "--model", "laminar", "--level", "tiny", "--threads", "1",
                "--study", st)
    assert r.exit_code == 0, r.output
    h = read_history(st / "results" / "steady_a0.h5")
    assert h.complete and h.attrs["flow_model"] == "laminar" and h.attrs["steady_status"] in ("converged", "settled")
    # on a flat plate at alpha 0 all of the axial force is skin friction
    assert h.data["CA_visc"].iloc[-1] == pytest.approx(h.data["CA"].iloc[-1], rel=1e-6)
    case = st / "cases" / "steady_a0"
    assert json.loads((case / "case.json").read_text())["flow"]["model"] == "laminar"
    assert "model = laminar" in (case / "solver.cfg").read_text().splitlines()
    cf = plate_skin_friction(read_surface(case), RE_LAMINAR)
    sel = cf[(cf["re_x"] >= 1e4) & (cf["re_x"] <= 8e4)]
    assert len(sel) >= 8
    err = sel["cf_sqrt_re"] / blasius()["cf_sqrt_re"] - 1
    assert err.abs().max() < 0.02, sel.to_string()
    assert cf["y_plus"].max() < 2.0  # the first cell inside the viscous sublayer everywhere
    # `fosc report` splits the forces: all of CA is viscous, CN is pressure (the leading edge)
    r = _invoke("report", "--study", st)
    assert r.exit_code == 0, r.output
    md = (st / "report" / "summary.md").read_text()
    assert "## Pressure and viscous forces" in md and "| steady_a0 | laminar | tiny |" in md


def test_checkpoint_of_another_flow_model_is_not_resumed(tmp_path, tiny):
    """The flow model is part of the resume stamp (the rendered solver.cfg): a laminar case resumes
    its own checkpoint, the same case as Euler (or SA) starts afresh."""
    import fosc.solver_adapters  # noqa: F401 - registers the bundled adapter
    from fosc.adapter import get_adapter
    from fosc.case import make_job
    from fosc.layout import Study

    mesh, _ = tiny
    adapter = get_adapter("bundled")
    study = Study(tmp_path)

    def restart(model: str) -> str:
        spec = apply_overrides(load_spec("flatplate-laminar"), model=model, mode="steady", alpha=0.0)
        job = make_job(spec, study, mesh, threads=1)
        adapter.prepare(job)
        (job.case_dir / "checkpoint.bin").write_bytes(b"x")  # a checkpoint of this run
        cfg = (job.case_dir / "solver.cfg").read_text().splitlines()
        assert f"model = {model}" in cfg
        return next(line for line in cfg if line.startswith("restart"))

    assert restart("laminar") == "restart = 0"  # a fresh case
    assert restart("laminar") == "restart = 1"  # the same inputs: resume
    assert restart("euler") == "restart = 0"
    assert restart("sa") == "restart = 0"
