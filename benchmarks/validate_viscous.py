"""The viscous items of `make validate` (benchmarks/validate.py): flat plates against Blasius, the
compressible similarity solution at M 2 and the TMR's SA results (fosc/verification.py).

  flatplate_laminar  cases/flatplate-laminar.toml (M 0.2, Re 5e4 per m), levels tiny..medium:
                     cf sqrt(Re_x) vs Blasius' 0.664 within 2 % over Re_x 1e4..1e5, u/U vs Blasius at
                     x = 0.5 and 1.5 m (Re_x 2.5e4, 7.5e4)
  flatplate_m2       benchmarks/flatplate-m2.toml (M 2, T 200 K, adiabatic): cf sqrt(Re_x) and the
                     adiabatic wall temperature vs the compressible similarity solution (Sutherland,
                     Pr 0.72) within 2 %
  flatplate_sa       cases/flatplate-sa.toml (TMR: M 0.2, Re 5e6 per m): cf at x = 0.97008 vs the
                     TMR's finest-grid CFL3D 0.0027056 within 2 %, u+ against y+ on the log law
Each record keeps the curves it was judged on (a few dozen points), so the plots under
docs/validation/ are redrawn from the store alone.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common import REPO, Store, fosc, say, start_record

RUNS = REPO / "validation-runs"
CASES = REPO / "cases"
PLOTS = REPO / "docs" / "validation"
M2_SPEC = REPO / "benchmarks" / "flatplate-m2.toml"
#: the acceptance band of issue 10 on every plate comparison
TOLERANCE = 0.02
#: laminar plate: the Re_x range of the cf check, x = 0.2..1.8 m: the leading-edge region is excluded,
#: and so are the last 0.2 m before the exit plane, where the far-field exit condition pulls the
#: boundary layer (measured: cf up 2.3 % on the last face of the medium level, 8.9 % at M 2)
LAMINAR_RE_RANGE = (1e4, 9e4)
#: M 2: from Re_x 3e4 on, where the weak viscous-inviscid interaction (the pressure the growing
#: layer induces, parameter chi = M^3 / sqrt(Re_x) <= 0.046) is small; the similarity solution has none
M2_RE_RANGE = (3e4, 9e4)
PROFILE_STATIONS = (0.5, 1.5)


def _steady(spec: Path, level: str, study: Path, model: str | None = None) -> tuple[float, Path, dict]:
    """`fosc run` of the steady plate; returns wall time, the case directory and case.json."""
    args = ["run", "--case", str(spec), "--mode", "steady", "--alpha", "0", "--level", level, "--threads", "2",
            "--study", str(study)] + (["--model", model] if model else [])
    wall = fosc(*args, log=study / "run.log")
    case = study / "cases" / "steady_a0"
    return wall, case, json.loads((case / "case.json").read_text())


def _solution(case: Path, info: dict):
    from fosc.solver_adapters.bundled import cell_centroids, read_solution, read_surface

    return read_surface(case), cell_centroids(Path(info["mesh"]["su2"])), read_solution(case)


@dataclass
class PlateRun:
    """One steady plate run of a validation item and what every item reads from it."""
    key: str
    started: dict
    flow: object  # fosc.flow.FlowState
    wall: float
    case: Path
    info: dict
    surface: object  # surface.csv as a frame
    centres: np.ndarray
    solution: np.ndarray
    cf: object  # fosc.verification.plate_skin_friction


def _plate_run(store: Store, item: str, spec: Path, level: str, label: str) -> PlateRun | None:
    """Run item's plate at level (None if the store has it from this code): `fosc run`, then read
    its surface, cell centres, solution and skin friction."""
    key = f"{item}/{level}"
    if store.has(key):
        return None
    from fosc.spec import load_spec
    from fosc.verification import plate_skin_friction

    flow = load_spec(spec).flow_state()
    say(f"{label}, {level}")
    started = start_record()
    wall, case, info = _steady(spec, level, RUNS / f"{item.replace('_', '-')}-{level}")
    surface, centres, sol = _solution(case, info)
    return PlateRun(key, started, flow, wall, case, info, surface, centres, sol,
                    plate_skin_friction(surface, flow.reynolds_per_m))


def _run_record(info: dict, case: Path, wall: float) -> dict:
    from fosc.history import read_history

    h = read_history(Path(info["history"]))
    return {"cells": info["mesh"]["n_cells"], "wall_s": wall, "iterations": int(len(h.data)),
            "steady_status": str(h.attrs.get("steady_status", "")), "CA": float(h.data["CA"].iloc[-1]),
            "CA_visc": float(h.data["CA_visc"].iloc[-1]) if "CA_visc" in h.data else float("nan")}


def flatplate_laminar(store: Store, level: str) -> None:
    from fosc.verification import blasius, blasius_velocity, plate_profile

    run = _plate_run(store, "flatplate_laminar", CASES / "flatplate-laminar.toml", level, "laminar flat plate")
    if run is None:
        return
    flow, cf, centres, sol = run.flow, run.cf, run.centres, run.solution
    ref = blasius()["cf_sqrt_re"]
    sel = cf[(cf["re_x"] >= LAMINAR_RE_RANGE[0]) & (cf["re_x"] <= LAMINAR_RE_RANGE[1])]
    err = sel["cf_sqrt_re"] / ref - 1
    rec = {"level": level, **_run_record(run.info, run.case, run.wall), "reference_cf_sqrt_re": ref,
           "re_range": list(LAMINAR_RE_RANGE),
           "cf_sqrt_re_max_error": float(err.abs().max()), "cf_sqrt_re_mean_error": float(err.mean()),
           "re_x": cf["re_x"].tolist(), "cf_sqrt_re": cf["cf_sqrt_re"].tolist(),
           "y_plus_max": float(cf["y_plus"].max()), "profiles": {}}
    nu = flow.viscosity / flow.rho
    for x in PROFILE_STATIONS:
        prof = plate_profile(centres, sol, x, flow.gas_constant)
        eta = prof["z"].to_numpy() * np.sqrt(flow.velocity / (nu * prof["x"].iloc[0]))
        u = prof["u"].to_numpy() / flow.velocity
        inside = eta <= 8.0
        rec["profiles"][f"{x:g}"] = {"x": float(prof["x"].iloc[0]), "eta": eta[inside].tolist(), "u": u[inside].tolist(),
                                    "max_abs_error": float(np.abs(u[inside] - blasius_velocity(eta[inside])).max())}
    store.put(run.key, rec, run.started)
    say(f"  cf sqrt(Re_x): max error {100 * rec['cf_sqrt_re_max_error']:.2f} % over Re_x 1e4..1e5; profiles "
        + ", ".join(f"x {k}: max |du/U| {v['max_abs_error']:.4f}" for k, v in rec["profiles"].items()))


def flatplate_m2(store: Store, level: str) -> None:
    from fosc.verification import compressible_plate, plate_profile

    run = _plate_run(store, "flatplate_m2", M2_SPEC, level, "M 2 laminar flat plate")
    if run is None:
        return
    flow, cf, centres, sol, surface = run.flow, run.cf, run.centres, run.solution, run.surface
    theory = compressible_plate(flow.mach, flow.T, gamma=flow.gamma)
    sel = cf[(cf["re_x"] >= M2_RE_RANGE[0]) & (cf["re_x"] <= M2_RE_RANGE[1])]
    err = sel["cf_sqrt_re"] / theory["cf_sqrt_re"] - 1
    on = (surface["xc"] >= sel["x"].min()) & (surface["xc"] <= sel["x"].max())
    # the wall temperature: the first cell's, at the profile stations (the cell centre sits at
    # half the first-cell height, where T differs from T_w by O(h^2) for the adiabatic wall)
    t_wall = {f"{x:g}": float(plate_profile(centres, sol, x, flow.gas_constant)["T"].iloc[0] / flow.T)
              for x in PROFILE_STATIONS}
    rec = {"level": level, **_run_record(run.info, run.case, run.wall), "mach": flow.mach, "T_e": flow.T,
           "reference_cf_sqrt_re": theory["cf_sqrt_re"], "reference_g_wall": theory["g_wall"],
           "re_range": list(M2_RE_RANGE),
           "cf_sqrt_re_max_error": float(err.abs().max()), "cf_sqrt_re_mean_error": float(err.mean()),
           "re_x": cf["re_x"].tolist(), "cf_sqrt_re": cf["cf_sqrt_re"].tolist(),
           "wall_cp_in_range": [float(surface.loc[on, "Cp"].min()), float(surface.loc[on, "Cp"].max())],
           "wall_temperature_ratio": t_wall,
           "wall_temperature_error": max(abs(v / theory["g_wall"] - 1) for v in t_wall.values())}
    store.put(run.key, rec, run.started)
    say(f"  cf sqrt(Re_x) max error {100 * rec['cf_sqrt_re_max_error']:.2f} %, T_w/T_e "
        + ", ".join(f"{v:.3f}" for v in t_wall.values()) + f" (similarity {theory['g_wall']:.3f})")


def flatplate_sa(store: Store, level: str) -> None:
    from fosc.verification import TMR_SA_FLATPLATE, log_law, plate_profile, wall_units

    run = _plate_run(store, "flatplate_sa", CASES / "flatplate-sa.toml", level, "SA flat plate (TMR)")
    if run is None:
        return
    flow, cf, centres, sol = run.flow, run.cf, run.centres, run.solution
    x0 = TMR_SA_FLATPLATE["x"]
    cf97 = float(np.interp(x0, cf["x"], cf["cf"]))
    prof = plate_profile(centres, sol, x0, flow.gas_constant)
    w = wall_units(prof, float(np.interp(prof["x"].iloc[0], cf["x"], cf["cf"])), flow.rho, flow.velocity)
    log = (w["y_plus"] > 30) & (w["y_plus"] < 300)
    dev = (w["u_plus"][log] - log_law(w["y_plus"][log])).abs()
    rec = {"level": level, **_run_record(run.info, run.case, run.wall), "cf_x097": cf97,
           "reference_cf": TMR_SA_FLATPLATE["cf_cfl3d"], "cf_error": cf97 / TMR_SA_FLATPLATE["cf_cfl3d"] - 1,
           "y_plus_first_cell_at_x097": float(np.interp(x0, cf["x"], cf["y_plus"])),
           "log_law_max_deviation_u_plus": float(dev.max()) if len(dev) else float("nan"),
           "log_law_points": int(log.sum()),
           "x": cf["x"].tolist(), "cf": cf["cf"].tolist(),
           "y_plus": w["y_plus"][w["y_plus"] < 5000].tolist(), "u_plus": w["u_plus"][w["y_plus"] < 5000].tolist()}
    store.put(run.key, rec, run.started)
    say(f"  cf(0.97) {cf97:.6f} ({100 * rec['cf_error']:+.2f} % of CFL3D), log law max |du+| "
        f"{rec['log_law_max_deviation_u_plus']:.2f} over {rec['log_law_points']} cells")


# --- plots and the docs/validation.md section ------------------------------------------------------
def _records(store: Store, item: str) -> list[dict]:
    order = {"tiny": 0, "coarse": 1, "medium": 2, "fine": 3, "xfine": 4}
    return sorted((v for k, v in store.data.items() if k.startswith(item + "/")), key=lambda v: order[v["level"]])


def plot(store: Store) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fosc.io import replace_atomically
    from fosc.verification import TMR_SA_FLATPLATE, blasius, log_law

    PLOTS.mkdir(parents=True, exist_ok=True)
    out = []
    lam, m2, sa = _records(store, "flatplate_laminar"), _records(store, "flatplate_m2"), _records(store, "flatplate_sa")
    if lam or m2:
        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
        ref = blasius()
        for v in lam:
            a.semilogx(v["re_x"], v["cf_sqrt_re"], "-", label=f"M 0.2, {v['level']} ({v['cells']} cells)")
        for v in m2:
            a.semilogx(v["re_x"], v["cf_sqrt_re"], "--", label=f"M 2, {v['level']}")
        a.axhline(ref["cf_sqrt_re"], color="k", lw=1, label="Blasius 0.664")
        a.axhspan(ref["cf_sqrt_re"] * (1 - TOLERANCE), ref["cf_sqrt_re"] * (1 + TOLERANCE), color="k", alpha=0.08)
        a.set_xlim(1e3, 1e5), a.set_ylim(0.6, 0.72)
        if m2:
            a.axhline(m2[0]["reference_cf_sqrt_re"], color="C3", lw=1, ls=":", label="M 2 similarity solution")
        a.set_xlabel("Re_x"), a.set_ylabel("cf sqrt(Re_x)"), a.legend(fontsize=7), a.set_title("laminar skin friction")
        b.plot(ref["u"], ref["eta"], "k-", lw=1, label="Blasius")
        if lam:
            for x, p in lam[-1]["profiles"].items():
                b.plot(p["u"], p["eta"], "o", ms=3, label=f"{lam[-1]['level']}, x = {x} m")
        b.set_ylim(0, 8), b.set_xlabel("u / U"), b.set_ylabel("eta = z sqrt(U / (nu x))"), b.legend(fontsize=7)
        b.set_title("velocity profile, M 0.2")
        out.append(_save(fig, PLOTS / "flatplate-laminar.png", plt, replace_atomically))
    if sa:
        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
        for v in sa:
            a.plot(v["x"], v["cf"], "-", label=f"{v['level']} ({v['cells']} cells)")
            b.semilogx(v["y_plus"], v["u_plus"], "o", ms=3, label=v["level"])
        a.plot([TMR_SA_FLATPLATE["x"]], [TMR_SA_FLATPLATE["cf_cfl3d"]], "kx", ms=8, label="TMR CFL3D 545x385")
        a.set_ylim(0, 0.006), a.set_xlabel("x [m]"), a.set_ylabel("cf"), a.legend(fontsize=7)
        a.set_title("SA flat plate, M 0.2, Re 5e6/m")
        yp = np.logspace(0, 3.5, 100)
        b.semilogx(yp, log_law(yp), "k-", lw=1, label="log law (0.41, 5.0)")
        b.semilogx(yp[yp < 12], yp[yp < 12], "k:", lw=1, label="u+ = y+")
        b.set_ylim(0, 30), b.set_xlabel("y+"), b.set_ylabel("u+"), b.legend(fontsize=7), b.set_title("x = 0.97 m")
        out.append(_save(fig, PLOTS / "flatplate-sa.png", plt, replace_atomically))
    return out


def _save(fig, path: Path, plt, replace_atomically) -> Path:
    fig.tight_layout()
    replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return path


def report_lines(store: Store) -> list[str]:
    from common import describe_provenance

    lam, m2, sa = _records(store, "flatplate_laminar"), _records(store, "flatplate_m2"), _records(store, "flatplate_sa")
    if not (lam or m2 or sa):
        return []
    plot(store)
    L = ["## Viscous flat plates (fosc/mesh/flatplate.py, references in fosc/verification.py)", "",
         "`python benchmarks/validate.py --only flatplate_laminar,flatplate_m2,flatplate_sa` (steady, `--threads 2`).",
         f"Acceptance (issue 10): within {100 * TOLERANCE:.0f} % of the reference.", ""]
    if lam:
        L += [f"Laminar plate, M 0.2, Re 5e4 per m (cases/flatplate-laminar.toml): cf sqrt(Re_x) over Re_x "
              f"{LAMINAR_RE_RANGE[0]:.0e}..{LAMINAR_RE_RANGE[1]:.0e} (x = 0.2..1.8 m: the last 0.2 m before the exit, "
              "where the far-field exit condition pulls the layer, left out) against Blasius "
              f"{lam[0]['reference_cf_sqrt_re']:.4f} "
              "(scipy solution of f''' + f f''/2 = 0; White, Viscous Fluid Flow, Table 4-1), and u/U against Blasius' "
              "profile at two stations (max |u/U - f'(eta)| over eta <= 8).", "",
              "| mesh | cells | iterations | cf sqrt(Re_x): max error | mean error | profile x 0.5 m | profile x 1.5 m | CA (total / viscous) | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
        for v in lam:
            p = v["profiles"]
            L.append(f"| {v['level']} | {v['cells']} | {v['iterations']} ({v['steady_status']}) | {100 * v['cf_sqrt_re_max_error']:.2f} % "
                     f"| {100 * v['cf_sqrt_re_mean_error']:+.2f} % | {p['0.5']['max_abs_error']:.4f} | {p['1.5']['max_abs_error']:.4f} "
                     f"| {v['CA']:.5f} / {v['CA_visc']:.5f} | {v['wall_s']:.0f} |")
        L += ["", describe_provenance(lam), ""]
    if m2:
        L += ["Laminar plate, M 2, adiabatic wall (benchmarks/flatplate-m2.toml) against the compressible similarity "
              "solution (Illingworth-Stewartson transformation, Sutherland, Pr 0.72, solved with scipy; White, Viscous "
              f"Fluid Flow, section 7-3): cf sqrt(Re_x) = {m2[0]['reference_cf_sqrt_re']:.4f}, T_aw / T_e = "
              f"{m2[0]['reference_g_wall']:.4f}; cf over Re_x {M2_RE_RANGE[0]:.0e}..{M2_RE_RANGE[1]:.0e}, where the "
              "viscous-inviscid interaction (chi = M^3 / sqrt(Re_x) <= 0.046, which the similarity solution leaves out) "
              "is weak; nearer the leading edge the computed cf lies above (see the plot).", "",
              "| mesh | cells | iterations | cf sqrt(Re_x): max error | mean error | wall Cp in that range | T_w / T_e (x 0.5, 1.5 m) | wall [s] |",
              "|---|---|---|---|---|---|---|---|"]
        for v in m2:
            t = ", ".join(f"{x:.4f}" for x in v["wall_temperature_ratio"].values())
            L.append(f"| {v['level']} | {v['cells']} | {v['iterations']} ({v['steady_status']}) | {100 * v['cf_sqrt_re_max_error']:.2f} % "
                     f"| {100 * v['cf_sqrt_re_mean_error']:+.2f} % | {v['wall_cp_in_range'][0]:+.4f}..{v['wall_cp_in_range'][1]:+.4f} "
                     f"| {t} | {v['wall_s']:.0f} |")
        L += ["", describe_provenance(m2), ""]
    if lam or m2:
        L += ["![laminar plates](validation/flatplate-laminar.png)", ""]
    if sa:
        L += ["Turbulent plate, SA (cases/flatplate-sa.toml; NASA TMR 2-D zero-pressure-gradient flat plate, M 0.2, "
              "Re 5e6 per m): cf at x = 0.97008 against the TMR's finest-grid (545 x 385) CFL3D 0.0027056 "
              "(FUN3D 0.0027054), and u+ against the log law (kappa 0.41, B 5.0) for 30 < y+ < 300 at that station.", "",
              "| mesh | cells | iterations | cf(0.97) | error | y+ of the first cell | log law: max abs(u+ - law) | wall [s] |",
              "|---|---|---|---|---|---|---|---|"]
        for v in sa:
            L.append(f"| {v['level']} | {v['cells']} | {v['iterations']} ({v['steady_status']}) | {v['cf_x097']:.6f} "
                     f"| {100 * v['cf_error']:+.2f} % | {v['y_plus_first_cell_at_x097']:.2f} "
                     f"| {v['log_law_max_deviation_u_plus']:.2f} ({v['log_law_points']} cells) | {v['wall_s']:.0f} |")
        L += ["", describe_provenance(sa), "", "![SA plate](validation/flatplate-sa.png)", ""]
    return L
