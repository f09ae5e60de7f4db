"""Mesh statistics for mesh.json: cell counts, boundary face counts, element quality."""
from __future__ import annotations

import numpy as np

from .su2 import VTK_NAME, cell_volumes


def stats(gmsh, mesh: dict) -> dict:
    xyz, cells, markers = mesh["xyz"], mesh["cells"], mesh["markers"]
    counts = {VTK_NAME[k]: int(len(v)) for k, v in sorted(cells.items())}
    vols = np.concatenate([cell_volumes(k, v, xyz) for k, v in cells.items()])
    out = {
        "n_cells": int(sum(counts.values())),
        "cells": counts,
        "n_points": int(len(xyz)),
        "boundaries": {n: int(sum(len(b) for b in blk.values())) for n, blk in sorted(markers.items())},
        "min_volume": float(vols.min()),
        "total_volume": float(vols.sum()),
        "n_reoriented": int(mesh["n_flipped"]),
        "bbox": [xyz.min(0).tolist(), xyz.max(0).tolist()],
    }
    # gmsh quality measures over the volume elements (gamma is defined for simplices and
    # prisms only, so hexahedra/pyramids are left out of it)
    etags, simplex = [], []
    for dim, ptag in gmsh.model.getPhysicalGroups(3):
        for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
            types, et, _ = gmsh.model.mesh.getElements(dim, ent)
            for ty, t in zip(types, et):
                etags.append(t)
                if int(ty) in (4, 6):
                    simplex.append(t)
    cat = lambda x: np.concatenate(x) if x else np.zeros(0, dtype=np.uint64)  # noqa: E731
    for name, tags in (("gamma", cat(simplex)), ("minSICN", cat(etags))):
        if len(tags) == 0:
            out[name] = None
            continue
        q = np.asarray(gmsh.model.mesh.getElementQualities(tags, name))
        out[name] = {"min": float(q.min()), "mean": float(q.mean()),
                     "frac_below_0.1": float((q < 0.1).mean())}
    return out


def summary(st: dict) -> str:
    cells = ", ".join(f"{v} {k}" for k, v in st["cells"].items())
    q = "".join(f"{k} min {st[k]['min']:.3f} mean {st[k]['mean']:.3f}; "
                for k in ("gamma", "minSICN") if st.get(k))
    return (f"{st['n_cells']} cells ({cells}), {st['n_points']} points; {q}"
            f"min volume {st['min_volume']:.3e} m^3")
