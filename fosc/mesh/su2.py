"""SU2 ASCII writer from the current gmsh model (physical groups only, named markers, VTK node
ordering with orientation checked geometrically)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

# gmsh element type -> (vtk id, n nodes)
GMSH_TO_VTK = {4: (10, 4), 6: (13, 6), 5: (12, 8), 7: (14, 5), 2: (5, 3), 3: (9, 4)}
VTK_NAME = {10: "tetra", 13: "wedge", 12: "hexahedron", 14: "pyramid", 5: "triangle", 9: "quad"}


def _triple(a, b, c):
    return np.einsum("ij,ij->i", np.cross(a, b), c)


def orient_vtk(vtk: int, conn: np.ndarray, xyz: np.ndarray) -> tuple[np.ndarray, int]:
    """Reorder element nodes in place to the VTK/SU2 convention; return (conn, n_flipped)."""
    p = xyz[conn]
    if vtk == 10:  # (0,1,2) normal points to 3
        s = _triple(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])
        bad = s < 0
        conn[bad] = conn[bad][:, [0, 2, 1, 3]]
    elif vtk == 13:  # (0,1,2) normal points away from (3,4,5)
        s = _triple(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3:6].mean(1) - p[:, 0:3].mean(1))
        bad = s > 0
        conn[bad] = conn[bad][:, [0, 2, 1, 3, 5, 4]]
    elif vtk == 12:  # (0,1,2,3) normal points to (4,5,6,7)
        s = _triple(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1], p[:, 4:8].mean(1) - p[:, 0:4].mean(1))
        bad = s < 0
        conn[bad] = conn[bad][:, [0, 3, 2, 1, 4, 7, 6, 5]]
    elif vtk == 14:  # (0,1,2,3) normal points to apex 4
        s = _triple(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1], p[:, 4] - p[:, 0:4].mean(1))
        bad = s < 0
        conn[bad] = conn[bad][:, [0, 3, 2, 1, 4]]
    else:
        return conn, 0
    return conn, int(bad.sum())


# faces with outward normals (right-hand rule) in VTK node ordering
WEDGE_FACES = [(0, 1, 2), (3, 5, 4), (0, 3, 4, 1), (1, 4, 5, 2), (2, 5, 3, 0)]
HEX_FACES = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def _tet_vol(a, b, c, d):
    return _triple(b - a, c - a, d - a) / 6.0


def cell_volumes(vtk: int, conn: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Signed volumes in the VTK convention (positive = valid), by tetrahedral decomposition."""
    p = xyz[conn]
    if vtk == 10:
        return _tet_vol(p[:, 0], p[:, 1], p[:, 2], p[:, 3])
    if vtk in (13, 12):
        faces = WEDGE_FACES if vtk == 13 else HEX_FACES
        c = p.mean(1)
        v = np.zeros(len(p))
        for f in faces:  # outward-ordered faces (VTK ordering), fans to the face centre
            fc = p[:, list(f)].mean(1)
            for k in range(len(f)):
                a, b = p[:, f[k]], p[:, f[(k + 1) % len(f)]]
                v -= _tet_vol(fc, a, b, c)
        return v
    if vtk == 14:
        return _tet_vol(p[:, 0], p[:, 1], p[:, 2], p[:, 4]) + _tet_vol(p[:, 0], p[:, 2], p[:, 3], p[:, 4])
    raise ValueError(vtk)


def collect(gmsh) -> dict:
    """Pull nodes, volume elements of physical volumes and boundary elements of named physical
    surfaces out of the current gmsh model. Returns xyz (N,3), cells [(vtk, conn)], markers
    {name: [(vtk, conn)]}, n_flipped."""
    tags, coord, _ = gmsh.model.mesh.getNodes()
    xyz_all = coord.reshape(-1, 3)
    index = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))

    def blocks(dim, ptag):
        out = {}
        for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
            types, _, ntags = gmsh.model.mesh.getElements(dim, ent)
            for t, nt in zip(types, ntags):
                if int(t) not in GMSH_TO_VTK:
                    raise RuntimeError(f"unsupported gmsh element type {t}")
                vtk, nn = GMSH_TO_VTK[int(t)]
                out.setdefault(vtk, []).append(index[nt.astype(np.int64)].reshape(-1, nn))
        return {k: np.concatenate(v) for k, v in out.items()}

    cells: dict[int, list] = {}
    for dim, ptag in gmsh.model.getPhysicalGroups(3):
        for vtk, conn in blocks(dim, ptag).items():
            cells.setdefault(vtk, []).append(conn)
    cells = {k: np.concatenate(v) for k, v in cells.items()}
    markers = {}
    for dim, ptag in gmsh.model.getPhysicalGroups(2):
        name = gmsh.model.getPhysicalName(dim, ptag)
        if not name:
            raise RuntimeError(f"physical surface {ptag} has no name")
        markers[name] = blocks(dim, ptag)
    # keep only referenced nodes, renumber 0..n-1
    used = np.zeros(len(tags), dtype=bool)
    for conn in cells.values():
        used[conn.ravel()] = True
    renum = np.cumsum(used) - 1
    xyz = xyz_all[used]
    cells = {k: renum[v] for k, v in cells.items()}
    markers = {n: {k: renum[v] for k, v in b.items()} for n, b in markers.items()}
    n_flipped = 0
    for k in list(cells):
        cells[k], nf = orient_vtk(k, cells[k], xyz)
        n_flipped += nf
    return {"xyz": xyz, "cells": cells, "markers": markers, "n_flipped": n_flipped}


def _write_rows(f, prefix: int | None, arr: np.ndarray, fmt: str, with_index: bool, start: int = 0):
    n = len(arr)
    if n == 0:
        return
    cols = [arr]
    if prefix is not None:
        cols.insert(0, np.full((n, 1), prefix, dtype=arr.dtype))
    data = np.hstack(cols)
    line = " ".join([fmt] * data.shape[1])
    if with_index:
        line += " %d"
        idx = np.arange(start, start + n)
        text = "\n".join(line % (*row, i) for row, i in zip(data.tolist(), idx.tolist()))
    else:
        text = "\n".join(line % tuple(row) for row in data.tolist())
    f.write(text + "\n")


def write_su2(path: Path, mesh: dict) -> None:
    xyz, cells, markers = mesh["xyz"], mesh["cells"], mesh["markers"]
    n_elem = sum(len(c) for c in cells.values())
    with open(path, "w") as f:
        f.write("% SU2 mesh written by fosc.mesh\n")
        f.write("NDIME= 3\n")
        f.write(f"NELEM= {n_elem}\n")
        start = 0
        for vtk in sorted(cells):
            _write_rows(f, vtk, cells[vtk], "%d", True, start)
            start += len(cells[vtk])
        f.write(f"NPOIN= {len(xyz)}\n")
        idx = np.arange(len(xyz))
        f.write("\n".join(f"{x:.15g} {y:.15g} {z:.15g} {i}" for (x, y, z), i in zip(xyz.tolist(), idx.tolist())))
        f.write("\n")
        f.write(f"NMARK= {len(markers)}\n")
        for name in sorted(markers):
            blocks = markers[name]
            f.write(f"MARKER_TAG= {name}\n")
            f.write(f"MARKER_ELEMS= {sum(len(b) for b in blocks.values())}\n")
            for vtk in sorted(blocks):
                _write_rows(f, vtk, blocks[vtk], "%d", False)


def read_su2_markers(path: Path) -> dict[str, int]:
    """Marker name -> element count, parsed from an SU2 ASCII file (meshio drops string tags)."""
    out = {}
    with open(path) as f:
        name = None
        for line in f:
            if line.startswith("MARKER_TAG="):
                name = line.split("=", 1)[1].strip()
            elif line.startswith("MARKER_ELEMS=") and name is not None:
                out[name] = int(line.split("=", 1)[1])
                name = None
    return out
