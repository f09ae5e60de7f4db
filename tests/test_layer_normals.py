"""Extrusion directions of the prism layers (fosc.mesh.layer_normals) and their use in the RANS
ANF mesh, on real gmsh at the tiny level."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fosc.mesh import build_mesh, quality
from fosc.mesh.layer_normals import CREASE_DEG, node_normals, stack_scale
from conftest import mesh_arrays

RE_ANF = 2.746e6  # rho V / mu of the ANF wind-tunnel free stream [1/m] (test_mesh_bl checks it)


def _box_corner(fan: int):
    """The corner of the unit cube's octant x, y, z <= 0 seen from outside (normals +x, +y, +z):
    the face z = 0 split into ``fan`` triangles round the corner, the other two into one each."""
    pts = [(0.0, 0.0, 0.0)]
    tris = []
    # z = 0 face (normal +z): a fan over the quarter x, y in [-1, 0] from the corner
    ang = np.linspace(math.pi, 1.5 * math.pi, fan + 1)
    for a in ang:
        pts.append((math.cos(a), math.sin(a), 0.0))
    for k in range(fan):
        tris.append((0, 1 + k, 2 + k))  # counter-clockwise seen from +z
    n = len(pts)
    pts += [(0.0, -1.0, 0.0), (0.0, 0.0, -1.0), (-1.0, 0.0, 0.0)]
    a, b, c = n, n + 1, n + 2
    tris.append((0, a, b))   # x = 0: (0,0,0), (0,-1,0), (0,0,-1): normal (+1, 0, 0)
    tris.append((0, b, c))   # y = 0: (0,0,0), (0,0,-1), (-1,0,0): normal (0, +1, 0)
    return np.array(pts), np.array(tris)


@pytest.mark.parametrize("fan", [1, 6])
def test_corner_normal_is_the_symmetric_direction_however_the_faces_are_split(fan):
    xyz, tris = _box_corner(fan)
    n, dev = node_normals(xyz, tris)
    assert np.allclose(n[0], np.ones(3) / math.sqrt(3), atol=1e-12)
    # the largest angle to an adjacent face normal: arccos(1/sqrt 3) = 54.7 deg, a crease
    assert dev[0] == pytest.approx(math.degrees(math.acos(1 / math.sqrt(3))), rel=1e-12)
    # gmsh's per-triangle mean leans onto the finely split face (what the angle weighting removes)
    p = xyz[tris]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1)[:, None]
    mean = fn.sum(0) / np.linalg.norm(fn.sum(0))
    assert (mean[2] > 0.8) == (fan == 6)


def test_flat_nodes_are_no_crease_and_the_stack_thins_linearly_towards_one():
    # a flat strip of triangles in z = 0 and a 90 deg edge along x = 0 (faces z = 0 and x = 0)
    xyz = np.array([(x, y, 0.0) for x in (-2.0, -1.0, 0.0) for y in (0.0, 1.0)]
                   + [(0.0, y, -1.0) for y in (0.0, 1.0)])
    idx = {tuple(p): i for i, p in enumerate(map(tuple, xyz))}
    q = lambda x, y, z: idx[(x, y, z)]  # noqa: E731
    tris = np.array([(q(-2, 0, 0), q(-1, 0, 0), q(-1, 1, 0)), (q(-2, 0, 0), q(-1, 1, 0), q(-2, 1, 0)),
                     (q(-1, 0, 0), q(0, 0, 0), q(0, 1, 0)), (q(-1, 0, 0), q(0, 1, 0), q(-1, 1, 0)),
                     (q(0, 0, 0), q(0, 0, -1), q(0, 1, -1)), (q(0, 0, 0), q(0, 1, -1), q(0, 1, 0))])
    n, dev = node_normals(xyz, tris)
    assert dev[q(-2, 0, 0)] == pytest.approx(0.0, abs=1e-6)
    assert dev[q(0, 0, 0)] == pytest.approx(45.0) and 45.0 > CREASE_DEG
    assert np.allclose(n[q(0, 0, 0)], np.array([1.0, 0.0, 1.0]) / math.sqrt(2))
    s = stack_scale(xyz, dev > CREASE_DEG, 0.3, 2.0)
    assert s[q(0, 0, 0)] == pytest.approx(0.3)                  # on the edge
    assert s[q(-1, 0, 0)] == pytest.approx(0.3 + 0.7 * 0.5)     # 1 from it, half the length
    assert s[q(-2, 0, 0)] == pytest.approx(1.0)                 # at the length
    assert np.all(stack_scale(xyz, dev > CREASE_DEG, 1.0, 2.0) == 1.0)


@pytest.fixture(scope="module")
def rans_meshes(tmp_path_factory):
    study = tmp_path_factory.mktemp("normals")
    bl = {"reynolds_per_m": RE_ANF}  # the default 15 layers
    own = build_mesh("anf", {}, "tiny", study, boundary_layer=bl)
    gm = build_mesh("anf", {}, "tiny", study, boundary_layer={**bl, "normals": "gmsh"})
    return own, gm


def test_own_normals_untwist_the_fin_root_prisms_and_thin_the_layers_at_the_edges(rans_meshes):
    own, gm = rans_meshes
    assert own.hash != gm.hash
    # gmsh's normals leave prisms with negative minSICN at the square fins' leading-edge root
    # corners (docs/rans.md); the angle-weighted ones do not
    assert gm.stats["minSICN"]["min"] < 0 < own.stats["minSICN"]["min"]
    meta = json.loads((own.directory / "mesh.json").read_text())["boundary_layer"]
    target = meta["first_cell_height"]
    h = quality.first_cell_heights(mesh_arrays(own), "wall")
    # flat walls keep the target; at the creases the stack is 0.3 of it and sheared (y+ lower
    # there, never higher)
    assert h["max"] == pytest.approx(target, rel=1e-6)
    assert 0.05 * target < h["min"] < 0.35 * target
    assert abs(h["median"] / target - 1) < 0.1


def test_rans_anf_spec_meshes_wedge_fins_with_layers_closed_and_conforming(tmp_path):
    """cases/anf-rans.toml (the user's RANS ANF: wedge fin leading edges, SA) builds its tiny
    mesh: prism layers on every wall face, closed cells, conforming prisms and tets."""
    from fosc.spec import load_spec
    from fosc.study import Study, build_case_mesh

    from test_mesh_bl import _assert_closed_and_valid

    spec = load_spec("anf-rans")
    assert spec.flow.model == "sa" and spec.body.params["fin_le_bevel_deg"] > 0
    mesh = build_case_mesh(spec, Study(tmp_path))
    meta = json.loads((mesh.directory / "mesh.json").read_text())
    assert meta["kind"] == "rans" and mesh.symmetry_factor == 1.0
    data = mesh_arrays(mesh)
    _assert_closed_and_valid(data)
    assert quality.first_cell_heights(data, "wall")["n_faces"] == mesh.stats["boundaries"]["wall"]
