"""Bevelled ANF fins and RANS (boundary-layer) meshes, on real gmsh at small size."""
from __future__ import annotations

import json
import math

import meshio
import numpy as np
import pytest

from fosc.mesh import MeshInputError, build_mesh, quality, su2
from fosc.mesh import anf as anf_mod
from fosc.mesh.boundary_layer import reynolds_per_m
from conftest import mesh_arrays
from fosc.spec import load_spec

D = 0.03175
RE_ANF = 2.746e6  # rho V / mu of the ANF wind-tunnel free stream [1/m] (checked below)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return tmp_path_factory.mktemp("bl")


def _assert_closed_and_valid(data: dict) -> None:
    assert min(su2.cell_volumes(k, c, data["xyz"]).min() for k, c in data["cells"].items()) > 0
    assert quality.closure(data) < 1e-12  # every cell's outward face-area vectors sum to zero
    # conforming: every face is shared by two cells or is a marker face, prisms and tets alike
    assert quality.face_matching(data) == {"over_used": 0, "unpaired_interior": 0,
                                           "boundary_not_on_cell": 0}


def _wall_faces(data: dict):
    xyz = data["xyz"]
    for conn in data["markers"]["wall"].values():
        p = xyz[conn]
        a = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        yield p.mean(1), a / np.linalg.norm(a, axis=1)[:, None], np.linalg.norm(a, axis=1)


# --- bevelled fins (Euler mesh) ----------------------------------------------------------------
@pytest.mark.parametrize("angle", [10.0, 25.0])
def test_bevelled_fin_section_has_the_wedge_angle(study, angle):
    p = anf_mod.Params(fin_le_bevel_deg=angle)
    r = build_mesh("anf", {"fin_le_bevel_deg": angle}, "tiny", study)
    data = mesh_arrays(r)
    x0, bevel = (p.length - p.fin_chord) * D, anf_mod.bevel_length(angle, p.fin_thickness) * D
    slopes, square_le, area = [], 0, 0.0
    for c, n, a in _wall_faces(data):
        area += a.sum()
        on_fin = (np.hypot(c[:, 1], c[:, 2]) > 0.6 * D) & (c[:, 0] < p.length * D - 1e-9)
        bevel_face = on_fin & (np.abs(n[:, 0]) > 1e-6)
        assert np.all(c[bevel_face, 0] < x0 + bevel + 1e-9)  # only the bevel faces slope in x
        slopes.append(np.degrees(np.arcsin(np.abs(n[bevel_face, 0]))))
        square_le += int((on_fin & (np.abs(n[:, 0]) > 0.999)).sum())
    slopes = np.concatenate(slopes)
    assert len(slopes) > 0 and square_le == 0
    assert np.allclose(slopes, angle, atol=1e-6)  # planar bevel faces: the angle asked for
    assert abs(area / anf_mod.wall_area(p) - 1) < 0.03  # the box fin's tolerance (test_mesh.py)
    assert r.stats["gamma"]["min"] > 0.1 and r.stats["minSICN"]["min"] > 0.1
    _assert_closed_and_valid(data)


def test_default_fins_stay_square_boxes():
    p = anf_mod.Params()
    assert p.fin_le_bevel_deg == 0 and p.fin_te_bevel_deg == 0
    assert anf_mod.fin_section(p) == [(9.0, -0.04), (10.0, -0.04), (10.0, 0.04), (9.0, 0.04)]


@pytest.mark.parametrize("params, field", [({"fin_le_bevel_deg": 1.0}, "fin_le_bevel_deg"),
                                           ({"fin_le_bevel_deg": 2.0, "fin_te_bevel_deg": 2.0},
                                            "longer than the fin chord")])
def test_bevel_out_of_range_is_rejected(study, params, field):
    with pytest.raises(MeshInputError) as info:
        build_mesh("anf", params, "tiny", study)
    assert field in info.value.message


# --- RANS meshes -------------------------------------------------------------------------------
def test_anf_unit_reynolds_number_is_the_wind_tunnel_one():
    """anf.md: Re_d = 0.086e6 at the wind-tunnel condition (Sutherland viscosity)."""
    flow = load_spec("anf").flow_state()
    re = reynolds_per_m(flow.rho, flow.velocity, flow.T)
    assert re * D == pytest.approx(0.086e6, rel=0.02)
    assert re == pytest.approx(RE_ANF, rel=0.002)


@pytest.fixture(scope="module")
def anf_rans(study):
    return build_mesh("anf", {}, "tiny", study,
                      boundary_layer={"reynolds_per_m": RE_ANF, "y_plus": 1.0, "layers": 10})


def test_anf_rans_mesh_has_prism_layers_of_the_target_height(anf_rans):
    r = anf_rans
    meta = json.loads((r.directory / "mesh.json").read_text())
    bl = meta["boundary_layer"]
    assert meta["kind"] == "rans" and r.symmetry_factor == 1.0
    assert set(r.markers) == {"wall", "farfield", "outflow"}  # full 360 deg model
    assert r.stats["cells"]["wedge"] > 0 and r.stats["cells"]["tetra"] > 0
    assert bl["layers"] == 10 and bl["y_plus_estimate"] == pytest.approx(1.0)
    assert bl["reynolds_x"] == pytest.approx(RE_ANF * 10 * D)
    data = mesh_arrays(r)
    h = quality.first_cell_heights(data, "wall")
    target = bl["first_cell_height"]
    assert h["n_faces"] == r.stats["boundaries"]["wall"]  # a prism on every wall face
    assert abs(h["median"] / target - 1) < 0.1
    # exactly the target on flat walls; lower only where the layers shear round edges
    assert h["max"] == pytest.approx(target, rel=1e-6)
    # the SU2 file carries the prisms
    m = meshio.read(r.su2)
    assert sum(len(c.data) for c in m.cells if c.type == "wedge") == r.stats["cells"]["wedge"]
    assert len(data["xyz"]) == len(m.points)


def test_anf_rans_mesh_is_closed_and_fills_the_domain(anf_rans):
    data = mesh_arrays(anf_rans)
    _assert_closed_and_valid(data)
    vol = sum(su2.cell_volumes(k, c, data["xyz"]).sum() for k, c in data["cells"].items()) / D**3
    xs = 0.5 / math.tan(math.radians(10))
    body = math.pi * 0.25 * xs / 3 + math.pi * 0.25 * (10 - xs) + 4 * 0.08 * 1.0 * 1.0
    exact = math.pi * 8**2 * (3 + 10 + 4) - body  # whole cylinder (faceting: ~2 % low on tiny)
    assert abs(vol / exact - 1) < 0.03, (vol, exact)


def test_plate_rans_mesh_has_hexahedral_layers(study):
    r = build_mesh("plate", {}, "tiny", study,
                   boundary_layer={"reynolds_per_m": 5e6, "y_plus": 1.0, "layers": 12})
    bl = json.loads((r.directory / "mesh.json").read_text())["boundary_layer"]
    assert r.stats["cells"]["hexahedron"] > 0 and r.stats["cells"]["wedge"] > 0
    data = mesh_arrays(r)
    _assert_closed_and_valid(data)
    h = quality.first_cell_heights(data, "wall")
    assert h["n_faces"] == r.stats["boundaries"]["wall"]
    assert h["min"] == pytest.approx(bl["first_cell_height"], rel=0.1)
    assert h["max"] == pytest.approx(bl["first_cell_height"], rel=0.1)
    vol = sum(su2.cell_volumes(k, c, data["xyz"]).sum() for k, c in data["cells"].items())
    assert vol == pytest.approx((4 * 4 - 0.015 / 2) * 0.05, rel=1e-9)  # domain - plate, exact


def test_euler_mesh_has_no_layers_and_its_own_hash(study, anf_rans):
    euler = build_mesh("anf", {}, "tiny", study)
    assert euler.hash != anf_rans.hash
    assert json.loads((euler.directory / "mesh.json").read_text())["kind"] == "euler"
    assert "boundary_layer" not in json.loads((euler.directory / "mesh.json").read_text())


@pytest.mark.parametrize("body, bl, text", [
    ("cone", {"reynolds_per_m": 1e6}, "no RANS"),
    ("anf", {"reynolds_per_m": RE_ANF, "layers": 0}, "layers"),
    ("anf", {"reynolds_per_m": RE_ANF, "layers": 40, "growth": 1.3}, "thick"),
    ("anf", {"y_plus": 1.0}, "reynolds_per_m"),
])
def test_bad_boundary_layer_input_is_rejected_before_meshing(study, body, bl, text):
    with pytest.raises(MeshInputError) as info:
        build_mesh(body, {}, "tiny", study, boundary_layer=bl)
    assert text in info.value.message


def test_rans_case_spec_meshes_with_the_flow_reynolds_number(tmp_path):
    from fosc.spec import validate_spec
    from fosc.study import Study, build_case_mesh

    data = load_spec("smoke").to_dict()
    data["mesh"].update(kind="rans", boundary_layer={"layers": 6, "growth": 1.3})
    spec = validate_spec(data, source="test")
    mesh = build_case_mesh(spec, Study(tmp_path))
    bl = json.loads((mesh.directory / "mesh.json").read_text())["boundary_layer"]
    flow = spec.flow_state()
    assert bl["inputs"]["reynolds_per_m"] == pytest.approx(reynolds_per_m(flow.rho, flow.velocity, flow.T))
    assert bl["layers"] == 6 and mesh.stats["cells"]["wedge"] > 0 and mesh.symmetry_factor == 1.0


def test_boundary_layer_table_without_rans_kind_is_rejected():
    from fosc.errors import FoscError
    from fosc.spec import validate_spec

    data = load_spec("smoke").to_dict()
    data["mesh"]["boundary_layer"] = {"layers": 6}
    with pytest.raises(FoscError) as info:
        validate_spec(data, source="test")
    assert "boundary_layer" in info.value.message


def test_too_thick_boundary_layer_of_a_case_spec_is_one_line_with_its_own_hint(tmp_path):
    """The spec path wraps the mesh helper's error: its message stays one line ("mesh: ..."), and
    the hint is the helper's, not a second hint glued into the message with a newline."""
    from fosc.errors import FoscError
    from fosc.spec import validate_spec
    from fosc.study import Study, build_case_mesh

    data = load_spec("smoke").to_dict()
    data["mesh"].update(kind="rans", boundary_layer={"layers": 40, "growth": 1.3})
    spec = validate_spec(data, source="test")
    with pytest.raises(FoscError) as info:
        build_case_mesh(spec, Study(tmp_path))
    assert info.value.message.startswith("mesh: boundary layer") and "\n" not in info.value.message
    assert "fit with this growth and first cell" in info.value.message  # says how many layers would do
    assert info.value.hint == "change [mesh.boundary_layer]" and info.value.exit_code == 2
    assert not any(tmp_path.rglob("mesh.su2"))  # rejected before meshing


def test_layers_fit_gives_the_most_layers_each_level_allows():
    """layers = "fit": one RANS spec meshes at every level; the stack is the thickest of the
    spec's first cell and growth that stays within the level's limit (half the fin-edge cells)."""
    from fosc.mesh import rans, resolve_boundary_layer, resolve_params
    from fosc.mesh.boundary_layer import layer_heights

    p = resolve_params("anf", {})
    counts = []
    for level in ("tiny", "coarse", "medium", "fine"):
        bl = resolve_boundary_layer("anf", p, {"reynolds_per_m": RE_ANF, "layers": "fit"}, level)
        limit = rans.layer_limit("anf", p, level)
        n = bl["layers"]
        assert bl["total_thickness"] <= limit < layer_heights(bl["first_cell_height"], bl["growth"], n + 1)[-1]
        assert bl["inputs"]["layers"] == "fit"  # the spec's word is what the mesh hash holds
        rans.check_layers("anf", p, level, bl)
        counts.append(n)
    assert counts == sorted(counts, reverse=True) and counts[-1] >= 1 and counts[0] > counts[-1]


@pytest.mark.parametrize("body, bl, text", [
    ("plate", {"reynolds_per_m": 1e6, "layers": "fit"}, "no feature"),
    ("anf", {"reynolds_per_m": RE_ANF, "layers": "fit", "y_plus": 400.0}, "not even one layer"),
    ("anf", {"reynolds_per_m": RE_ANF, "layers": "many"}, "layers"),
])
def test_layers_fit_is_rejected_where_nothing_can_fit(study, body, bl, text):
    with pytest.raises(MeshInputError) as info:
        build_mesh(body, {}, "tiny", study, boundary_layer=bl)
    assert text in info.value.message
