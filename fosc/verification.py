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


def oblique_shock_pressure_ratio(mach: float, shock_angle: float, gamma: float = 1.4) -> float:
    mn2 = (mach * np.sin(shock_angle)) ** 2
    return 1.0 + 2.0 * gamma / (gamma + 1.0) * (mn2 - 1.0)


def cone_shock_angle(case_dir: Path, mesh_path: Path, p_inf: float, mach: float, length: float,
                     stations=(0.5, 0.6, 0.7, 0.8), gamma: float = 1.4) -> float:
    """Shock angle of a cone solution: where the pressure is half-way up the shock jump.

    Behind a conical shock the pressure keeps rising towards the cone (isentropic
    compression), so the half-way point between free stream and *cone* pressure lies inside
    the compression, not at the shock. The jump belongs to the shock angle itself, so the
    angle is found self-consistently (bisection): the angle beta whose oblique-shock jump has
    its half-way pressure crossed, outermost, at beta (cells binned in radius to average out
    the tetrahedral noise).
    """
    sol = read_solution(case_dir)
    xc = cell_centroids(mesh_path)
    r = np.hypot(xc[:, 1], xc[:, 2])
    p = sol[:, 4]
    angles = []
    for s in stations:
        x0 = s * length
        slab = np.abs(xc[:, 0] - x0) < 0.03 * length
        rs, ps = r[slab], p[slab]
        edges = np.linspace(rs.min(), rs.max(), 60)
        idx = np.digitize(rs, edges)
        rb = np.array([rs[idx == i].mean() for i in range(1, len(edges)) if np.any(idx == i)])
        pb = np.array([ps[idx == i].mean() for i in range(1, len(edges)) if np.any(idx == i)])
        def crossing(beta: float) -> float:
            p_mid = p_inf * (1.0 + 0.5 * (oblique_shock_pressure_ratio(mach, beta, gamma) - 1.0))
            above = np.nonzero(pb > p_mid)[0]
            if above.size == 0:
                return 0.0
            i = above[-1]
            if i + 1 >= rb.size:
                return np.pi / 2
            f = (pb[i] - p_mid) / (pb[i] - pb[i + 1])
            return float(np.arctan2(rb[i] + f * (rb[i + 1] - rb[i]), x0))

        # crossing(beta) - beta > 0 near the Mach angle (no jump), < 0 for a strong shock
        lo, hi = np.arcsin(1.0 / mach) + 1e-4, np.radians(60.0)
        for _ in range(60):
            beta = 0.5 * (lo + hi)
            if crossing(beta) > beta:
                lo = beta
            else:
                hi = beta
        angles.append(np.degrees(beta))
    if not angles:
        raise RuntimeError("no shock found in the cone solution")
    return float(np.median(angles))
