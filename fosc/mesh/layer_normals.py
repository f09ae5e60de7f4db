"""Extrusion directions of the prism layers: our own node normals, thinned at the walls' creases.

gmsh's boundary-layer extrusion (``geo.extrudeBoundaryLayer``) moves every wall node along the
mean of the normals of the triangles around it, counted per triangle. Where faces meet at an
edge or corner the triangles of one face can outnumber the others' many times over (a fin's
square leading edge is 0.08 d wide, its side faces 1 d), so the direction leans onto one face and
the prisms on the other faces are sheared almost flat: on the ANF tiny RANS mesh the lateral
edges of the prisms at the fin leading-edge root corner lay 88.7 deg off the wall normal, and
gmsh's minSICN was negative there.

Here instead:
- the **angle-weighted node normal** (G. Thuermer and C. A. Wuethrich, "Computing vertex
  normals from polygonal facets", Journal of Graphics Tools 3(1), 1998): the normals of the
  triangles round a node weighted by the triangle's angle at the node, so the direction depends
  on the faces' geometry, not on how finely each face is meshed (the bisector at an edge, the
  symmetric direction at a box corner);
- **local thinning** of the whole layer stack near creases (nodes where the node normal is more
  than ``CREASE_DEG`` off an adjacent triangle's normal: fin edges and corners, the fin-body
  junction, the base rim): the stack height is scaled by ``edge_scale`` at a crease node and
  rises linearly to 1 over the distance ``length`` from the nearest crease node. A thinner stack
  there keeps the sheared and the converging (concave) prisms small, the usual remedy of
  boundary-layer marching at ridges and corners (S. Garimella and M. Shephard, "Boundary layer
  mesh generation for viscous flow simulations", IJNME 49, 2000: height reduction where the
  layers would collide or distort). The first cell height shrinks there by the same factor
  (y+ below the target, never above).

The directions and scales go to gmsh as a vector list view on the wall triangles (a vector view
gives the extrusion vector itself, its length the height scale). The wall is meshed twice: once
here to get its nodes (then cleared), once by the real mesh generation, which gives the same
surface mesh (same geometry, sizes and algorithm).
"""
from __future__ import annotations

import numpy as np

#: a node is on a crease where its normal is this far off an adjacent triangle's normal
#: (a 90 deg edge: 45 deg; the 10 deg cone-cylinder shoulder: 5 deg, not a crease)
CREASE_DEG = 20.0


def node_normals(xyz: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle-weighted unit normals per node (``xyz`` (n, 3), ``tris`` (m, 3) node indices,
    oriented like gmsh's triangles) and per node the largest angle [deg] between its normal and
    an adjacent triangle's normal."""
    p = xyz[tris]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    fn /= np.linalg.norm(fn, axis=1)[:, None]
    n = np.zeros_like(xyz)
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cosw = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        ang = np.arccos(np.clip(cosw, -1.0, 1.0))
        np.add.at(n, tris[:, k], ang[:, None] * fn)
    n /= np.linalg.norm(n, axis=1)[:, None]
    dev = np.zeros(len(xyz))
    for k in range(3):
        c = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[tris[:, k]], fn), -1.0, 1.0)))
        np.maximum.at(dev, tris[:, k], c)
    return n, dev


def stack_scale(xyz: np.ndarray, crease: np.ndarray, edge_scale: float, length: float) -> np.ndarray:
    """Height scale per node: ``edge_scale`` on the crease nodes, rising linearly with the
    distance to the nearest of them to 1 at ``length``."""
    if edge_scale >= 1.0 or not crease.any():
        return np.ones(len(xyz))
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(xyz[crease]).query(xyz)
    return edge_scale + (1.0 - edge_scale) * np.clip(dist / length, 0.0, 1.0)


def extrusion_view(walls: list[int], edge_scale: float, length: float) -> int:
    """Mesh the wall surfaces ``walls`` (2-D), build the extrusion vectors and return the index
    of the gmsh vector view for ``extrudeBoundaryLayer(viewIndex=...)``; the 2-D mesh is
    cleared again."""
    import gmsh

    gmsh.model.mesh.generate(2)
    tags, coords, _ = gmsh.model.mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    xyz = np.asarray(coords).reshape(-1, 3)
    tri = []
    for s in walls:
        etypes, _, enodes = gmsh.model.mesh.getElements(2, s)
        for et, nodes in zip(etypes, enodes):
            if et != 2:  # 3-node triangles only: the walls are triangulated
                raise RuntimeError(f"wall surface {s}: element type {et}, expected triangles")
            tri.append(np.asarray(nodes, dtype=np.int64).reshape(-1, 3))
    used, tris = np.unique(np.concatenate(tri), return_inverse=True)
    tris = tris.reshape(-1, 3)
    order = np.argsort(tags)
    pts = xyz[order[np.searchsorted(tags[order], used)]]
    n, dev = node_normals(pts, tris)
    crease = dev > CREASE_DEG
    scale = stack_scale(pts, crease, edge_scale, length)
    vec = n * scale[:, None]
    gmsh.model.mesh.clear()
    # list data "VT": per triangle the 3 x's, 3 y's, 3 z's, then the 3 nodes' vectors
    p = pts[tris]
    v = vec[tris]
    data = np.concatenate([p[:, :, 0], p[:, :, 1], p[:, :, 2], v.reshape(-1, 9)], axis=1)
    view = gmsh.view.add("fosc layer extrusion vectors")
    gmsh.view.addListData(view, "VT", len(tris), data.ravel().tolist())
    return gmsh.view.getIndex(view)
