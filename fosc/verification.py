"""Numbers a solver must reproduce (../shared/reference/verification.md), measured from its output.

Each function reads what a solver run left on disk (surface.csv, solution.bin, the mesh) and
returns the quantity the exact result speaks about; the tests and `make validate` compare.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np
import pandas as pd

# verification.md section 1, linearised supersonic thin-plate theory (rates scaled by c/(2V)).


def plate_theory(mach: float, h: float) -> dict[str, float]:
    b = np.sqrt(mach**2 - 1.0)
    cmq = -(8.0 / b) * (1.0 / 3.0 - h + h * h)
    cmad = (8.0 / b**3) * (1.0 / 3.0 - h / 2.0)
    return {
        "CN_alpha": 4.0 / b,
        "Cm_alpha": (4.0 / b) * (h - 0.5),
        "Cmq": cmq,
        "Cm_alphadot": cmad,
        "damping_sum": -(8.0 / (3.0 * b**3)) * (b * b * (1 - 3 * h + 3 * h * h) - (1 - 1.5 * h)),
    }


CONE_M196 = {"shock_angle_deg": 31.85, "surface_cp": 0.1056, "surface_mach": 1.798}


def read_solution(case_dir: Path) -> np.ndarray:
    """solution.bin of the bundled solver: int64 n_cells, then n_cells x (rho, u, v, w, p)."""
    raw = Path(case_dir, "solution.bin").read_bytes()
    n = int(np.frombuffer(raw[:8], dtype=np.int64)[0])
    return np.frombuffer(raw[8:], dtype=np.float64, count=5 * n).reshape(n, 5)


def cell_centroids(mesh_path: Path) -> np.ndarray:
    """Vertex-average centroids of the volume cells, in the solver's element order."""
    mesh = meshio.read(mesh_path)
    centres = []
    for block in mesh.cells:
        if block.dim == 3:
            centres.append(mesh.points[block.data].mean(axis=1))
    return np.concatenate(centres)


def cone_surface_cp(case_dir: Path, length: float, window=(0.4, 0.9)) -> float:
    """Mean Cp over the conical surface away from the tip and the base (x/L in window)."""
    surf = pd.read_csv(Path(case_dir, "surface.csv"))
    x = surf["xc"] / length
    sel = (x > window[0]) & (x < window[1])
    return float(surf.loc[sel, "Cp"].mean())


def cone_shock_angle(case_dir: Path, mesh_path: Path, p_inf: float, p_cone: float, length: float,
                     stations=(0.5, 0.6, 0.7, 0.8)) -> float:
    """Shock angle from where the pressure crosses the mid value between free stream and cone.

    At each station x the cells in a thin slab are sorted by distance from the axis; the
    outermost crossing of p_mid (the shock, not the expansion at the tip) gives r_s.
    """
    sol = read_solution(case_dir)
    xc = cell_centroids(mesh_path)
    r = np.hypot(xc[:, 1], xc[:, 2])
    p = sol[:, 4]
    p_mid = 0.5 * (p_inf + p_cone)
    angles = []
    for s in stations:
        x0 = s * length
        slab = np.abs(xc[:, 0] - x0) < 0.03 * length
        order = np.argsort(r[slab])
        rs, ps = r[slab][order], p[slab][order]
        above = np.nonzero(ps > p_mid)[0]
        if above.size == 0:
            continue
        i = above[-1]
        if i + 1 >= rs.size:
            continue
        # linear interpolation between the last cell above p_mid and the next one outside
        f = (ps[i] - p_mid) / (ps[i] - ps[i + 1])
        r_shock = rs[i] + f * (rs[i + 1] - rs[i])
        angles.append(np.degrees(np.arctan2(r_shock, x0)))
    if not angles:
        raise RuntimeError("no shock found in the cone solution")
    return float(np.median(angles))
