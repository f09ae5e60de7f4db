"""Numbers a solver must reproduce (docs/reference.md, "Verification cases"), and the quantities
of a solution they speak about.

The functions take arrays (cell centres, pressures, a surface table), not files: reading a
solver's output is its adapter's job (solver_adapters/bundled.py); the tests and `make validate`
read, call these and compare.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

#: the ANF at alpha 0 (docs/reference.md, "Reference values at alpha = 0"): M 1.96, moment reference
#: 6.1 d, per radian, rates scaled by d/(2V); transient RANS (SA), pitching mode
ANF_RANS_ALPHA0 = {"alpha_deg": 0.0, "Cm_alpha": -16.5, "damping_sum": -268.7}

# docs/reference.md, verification case 1: linearised supersonic thin-plate theory (rates scaled by c/(2V)).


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

# --- viscous flat plates (docs/reference.md, verification cases 5-8) --------------------------------
# The laminar references are similarity solutions computed here with scipy (solve_bvp), not
# tables; tests/test_verification_viscous.py compares them with the published values.

#: NASA Turbulence Modeling Resource, "2D Zero Pressure Gradient Flat Plate Validation Case", SA
#: results ("SA Expected Results", FlatPlate/SA/cf_convergence.dat): cf at x = 0.97008 on the finest
#: (545 x 385) grid, M 0.2, Re 5e6 per unit length, T 540 R
TMR_SA_FLATPLATE = {"x": 0.97008, "cf_cfl3d": 0.0027056, "cf_fun3d": 0.0027054, "mach": 0.2,
                    "reynolds_per_length": 5.0e6}
#: the log law of the wall u+ = ln(y+) / kappa + B (the constants the TMR's SA pages use)
LOG_LAW = {"kappa": 0.41, "B": 5.0}


def log_law(y_plus):
    """u+ of the log law at y+ (valid for about 30 < y+ < 0.2 delta+)."""
    return np.log(np.asarray(y_plus, dtype=float)) / LOG_LAW["kappa"] + LOG_LAW["B"]


def blasius(eta_max: float = 12.0, n: int = 2001) -> dict:
    """The Blasius solution f''' + f f'' / 2 = 0, f(0) = f'(0) = 0, f'(inf) = 1, with
    eta = y sqrt(U / (nu x)) and u / U = f'(eta) (F. M. White, Viscous Fluid Flow, section 4-3).
    Returns eta, f, u / U = f', f''(0) (0.33206) and cf sqrt(Re_x) = 2 f''(0) (0.664)."""
    from scipy.integrate import solve_bvp

    eta = np.linspace(0.0, eta_max, n)
    guess = np.vstack([eta - 1.7 * (1 - np.exp(-eta)), 1 - np.exp(-eta), np.exp(-eta) / 3])
    sol = solve_bvp(lambda x, y: np.vstack([y[1], y[2], -0.5 * y[0] * y[2]]),
                    lambda a, b: np.array([a[0], a[1], b[1] - 1.0]), eta, guess, tol=1e-10, max_nodes=100000)
    if not sol.success:
        raise RuntimeError(f"Blasius solution did not converge: {sol.message}")
    y = sol.sol(eta)
    return {"eta": eta, "f": y[0], "u": y[1], "fpp0": float(y[2][0]), "cf_sqrt_re": float(2 * y[2][0])}


def blasius_velocity(eta) -> np.ndarray:
    """u / U of the Blasius profile at eta = y sqrt(U / (nu x)) (1 beyond the solved range)."""
    b = blasius()
    return np.interp(np.asarray(eta, dtype=float), b["eta"], b["u"], right=1.0)


def compressible_plate(mach: float, T_e: float, prandtl: float = 0.72, gamma: float = 1.4,
                       linear_viscosity: bool = False, eta_max: float = 10.0, n: int = 2001) -> dict:
    """Laminar compressible flat plate with an adiabatic wall: the similarity solution of the
    boundary-layer equations after the Illingworth-Stewartson (Howarth-Dorodnitsyn)
    transformation (F. M. White, Viscous Fluid Flow, section 7-3):

        (C f'')' + f f'' = 0,   (C g' / Pr)' + f g' + (gamma - 1) M^2 C f''^2 = 0,

    eta = sqrt(U / (2 nu_e x)) int rho / rho_e dy, u / U = f', g = T / T_e, and the Chapman-Rubesin
    parameter C = rho mu / (rho_e mu_e) from Sutherland's law (fosc.flow; `linear_viscosity`: mu ~ T,
    C = 1, where the momentum equation is Blasius' and, with Pr = 1, T_aw is the total temperature),
    with f(0) = f'(0) = 0, g'(0) = 0, f'(inf) = 1, g(inf) = 1.

    Returns cf sqrt(Re_x) = sqrt(2) C_w f''(0), the wall temperature ratio g_w = T_aw / T_e, the
    recovery factor r = (g_w - 1) / ((gamma - 1) M^2 / 2) and the profile u / U against the Blasius
    variable eta_B = y sqrt(U / (nu_e x)) = sqrt(2) int g d eta."""
    from scipy.integrate import cumulative_trapezoid, solve_bvp

    from fosc.flow import SUTHERLAND_S

    s = SUTHERLAND_S / T_e
    heat = (gamma - 1.0) * mach**2

    def chapman(g):
        if linear_viscosity:
            return np.ones_like(g)
        g = np.maximum(g, 1e-6)
        return np.sqrt(g) * (1.0 + s) / (g + s)

    def rhs(x, y):  # y = f, f', C f'', g, C g' / Pr
        f, fp, tau, g, q = y
        c = chapman(g)
        return np.vstack([fp, tau / c, -f * tau / c, prandtl * q / c, -f * prandtl * q / c - heat * tau**2 / c])

    def bc(a, b):
        return np.array([a[0], a[1], a[4], b[1] - 1.0, b[3] - 1.0])

    eta = np.linspace(0.0, eta_max, n)
    g_w = 1.0 + np.sqrt(prandtl) * 0.5 * heat  # starting guess: recovery factor sqrt(Pr)
    decay, bump = np.exp(-eta), np.exp(-eta**2 / 2)
    guess = np.vstack([eta - 1.2 * (1 - decay), 1 - decay, 0.47 * decay, 1 + (g_w - 1) * bump,
                       -(g_w - 1) * eta * bump])
    sol = solve_bvp(rhs, bc, eta, guess, tol=1e-9, max_nodes=200000)
    if not sol.success:
        raise RuntimeError(f"compressible flat-plate solution did not converge: {sol.message}")
    y = sol.sol(eta)
    gw = float(y[3][0])
    return {"mach": mach, "T_e": T_e, "prandtl": prandtl, "cf_sqrt_re": float(np.sqrt(2.0) * y[2][0]),
            "g_wall": gw, "recovery_factor": (gw - 1.0) / (0.5 * heat) if heat else float("nan"),
            "eta": eta, "eta_blasius": np.sqrt(2.0) * cumulative_trapezoid(y[3], eta, initial=0.0),
            "u": y[1], "g": y[3]}


def eckert_reference_cf(mach: float, T_e: float, T_w: float) -> float:
    """cf sqrt(Re_x) of the laminar flat plate by Eckert's reference-temperature method (White,
    Viscous Fluid Flow, section 7-4): T* / T_e = 0.5 + 0.039 M^2 + 0.5 T_w / T_e and
    cf sqrt(Re_x) = 0.664 sqrt(C*), C* = rho* mu* / (rho_e mu_e) = (mu(T*) / mu(T_e)) T_e / T*."""
    from fosc.flow import sutherland_viscosity

    t_star = T_e * (0.5 + 0.039 * mach**2 + 0.5 * T_w / T_e)
    c_star = sutherland_viscosity(t_star) / sutherland_viscosity(T_e) * T_e / t_star
    return 0.664 * float(np.sqrt(c_star))


def cone_surface_cp(surface: pd.DataFrame, length: float, window=(0.4, 0.9)) -> float:
    """Mean Cp over the conical surface away from the tip and the base (x/L in window); `surface`:
    one row per wall face with its centre xc and Cp."""
    surf = surface
    x = surf["xc"] / length
    sel = (x > window[0]) & (x < window[1])
    return float(surf.loc[sel, "Cp"].mean())


def oblique_shock_pressure_ratio(mach: float, shock_angle: float, gamma: float = 1.4) -> float:
    mn2 = (mach * np.sin(shock_angle)) ** 2
    return 1.0 + 2.0 * gamma / (gamma + 1.0) * (mn2 - 1.0)


def cone_shock_angle(centres: np.ndarray, pressure: np.ndarray, p_inf: float, mach: float, length: float,
                     stations=(0.5, 0.6, 0.7, 0.8), gamma: float = 1.4) -> float:
    """Shock angle of a cone solution: where the pressure is half-way up the shock jump.

    Behind a conical shock the pressure keeps rising towards the cone (isentropic
    compression), so the half-way point between free stream and *cone* pressure lies inside
    the compression, not at the shock. The jump belongs to the shock angle itself, so the
    angle is found self-consistently (bisection): the angle beta whose oblique-shock jump has
    its half-way pressure crossed, outermost, at beta (cells binned in radius to average out
    the tetrahedral noise). `centres`: (n, 3) cell centres, `pressure`: (n,) cell pressures.
    """
    xc = np.asarray(centres)
    r = np.hypot(xc[:, 1], xc[:, 2])
    p = np.asarray(pressure)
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


def galilean_check(case: str | Path, level: str, study_dir: Path, w_over_v: float = 0.05,
                   flow_times: float = 30.0, steps: int = 120, mesh_root: Path | None = None,
                   settings: dict | None = None) -> dict:
    """docs/reference.md, verification case 4: plunging at constant normal velocity w gives, once steady, the moment
    of the steady body at alpha0 + atan(w/V) in a free stream of speed sqrt(V^2 + w^2).

    Runs the same mesh twice with the bundled solver (from the registry of fosc.adapter): a time-accurate run whose pivot moves
    down at w for `flow_times` reference-length flow times, and a steady run at the
    equivalent incidence and speed (same static state). Returns both dimensional moments
    (each run normalises with its own speed, so the coefficients are rescaled by V^2).
    """
    import math

    from fosc.adapter import get_adapter
    from fosc.case import build_case_mesh, make_job
    from fosc.flow import FlowState
    from fosc.layout import Study
    from fosc.motion import Kinematics
    from fosc.spec import apply_overrides, load_spec

    study = Study(Path(study_dir))
    spec = apply_overrides(load_spec(case), mode="plunge", alpha=0.0, level=level)
    mesh = build_case_mesh(spec, Study(Path(mesh_root)) if mesh_root else study)
    adapter = get_adapter("bundled")
    job = make_job(spec, study, mesh)
    V = job.flow.velocity
    w = w_over_v * V
    job.kinematics = Kinematics(alpha0=0.0, velocity=V, h_dot=lambda t: -w * np.ones_like(np.asarray(t, float)),
                                h_ddot=lambda t: np.zeros_like(np.asarray(t, float)), mode="custom")
    job.times = np.linspace(0.0, flow_times * spec.reference.length / V, steps + 1)
    job.name, job.case_dir = "plunge_constant", study.case_dir("plunge_constant")
    job.solver_settings = {**job.solver_settings, **(settings or {})}
    moving = adapter.run(job).data.iloc[-1]

    spec2 = apply_overrides(load_spec(case), mode="steady", alpha=math.degrees(math.atan(w_over_v)), level=level)
    job2 = make_job(spec2, study, mesh)
    f = job.flow
    W = math.hypot(V, w)
    job2.flow = FlowState(mach=W / math.sqrt(f.gamma * f.gas_constant * f.T), velocity=W, p=f.p, T=f.T,
                          rho=f.rho, gamma=f.gamma, gas_constant=f.gas_constant)
    job2.solver_settings = {**job2.solver_settings, **(settings or {}), "steady_tol": 1e-8, "steady_max_iter": 4000}
    steady = adapter.run(job2).data.iloc[-1]
    m_moving, m_steady = moving["Cm"] * V**2, steady["Cm"] * W**2
    return {"level": level, "w_over_V": w_over_v, "M_moving": float(m_moving), "M_steady": float(m_steady),
            "relative_difference": float(m_moving / m_steady - 1),
            "N_moving": float(moving["CN"] * V**2), "N_steady": float(steady["CN"] * W**2)}


# --- what a viscous plate solution says ----------------------------------------------------------
def plate_skin_friction(surface: pd.DataFrame, reynolds_per_m: float, x_le: float = 0.0) -> pd.DataFrame:
    """Skin friction along a flat plate from the solver's surface table (one row per wall face with
    its centre xc, the wall shear stress over q_inf cf_x, cf_y, cf_z and y_plus; docs/solver.md):
    per streamwise station (faces at the same x averaged over the span) x, Re_x, cf = cf_x (the
    streamwise component; the plate lies along x), cf sqrt(Re_x) and y_plus, sorted by x."""
    need = [c for c in ("xc", "cf_x", "y_plus") if c not in surface]
    if need:
        raise ValueError(f"the surface table has no {', '.join(need)} column(s): not a viscous solution")
    s = surface.assign(x=(surface["xc"] - x_le).round(12))
    g = s.groupby("x", sort=True).agg(cf=("cf_x", "mean"), y_plus=("y_plus", "mean")).reset_index()
    g = g[g["x"] > 0]
    g["re_x"] = g["x"] * reynolds_per_m
    g["cf_sqrt_re"] = g["cf"] * np.sqrt(g["re_x"])
    return g.reset_index(drop=True)


def plate_profile(centres: np.ndarray, solution: np.ndarray, x: float, gas_constant: float) -> pd.DataFrame:
    """The column of cells nearest the station `x` of a 2-D plate (x along the plate, z normal):
    z, u, rho, T per cell, sorted by z. `centres` (n, 3), `solution` (n, 5) = rho, u, v, w, p."""
    xc = np.asarray(centres)[:, 0]
    nearest = xc[np.argmin(np.abs(xc - x))]
    sel = np.abs(xc - nearest) < 1e-9 * max(1.0, abs(nearest))
    z, w = np.asarray(centres)[sel, 2], np.asarray(solution)[sel]
    order = np.argsort(z)
    rho, p = w[order, 0], w[order, 4]
    return pd.DataFrame({"x": nearest, "z": z[order], "u": w[order, 1], "rho": rho, "T": p / (rho * gas_constant)})


def wall_units(profile: pd.DataFrame, cf: float, rho_inf: float, velocity: float) -> pd.DataFrame:
    """y+ = z u_tau / nu_w and u+ = u / u_tau of a plate profile, u_tau = sqrt(tau_w / rho_w) with
    tau_w = cf q_inf; the wall's rho and nu are those of the first cell (adiabatic wall)."""
    from fosc.flow import sutherland_viscosity

    first = profile.iloc[0]
    tau = cf * 0.5 * rho_inf * velocity**2
    u_tau = np.sqrt(tau / first["rho"])
    nu_w = sutherland_viscosity(first["T"]) / first["rho"]
    return pd.DataFrame({"y_plus": profile["z"] * u_tau / nu_w, "u_plus": profile["u"] / u_tau})
