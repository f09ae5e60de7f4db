"""`make validate`: the bundled solver against exact and published numbers, full size.

Items (docs/reference.md, "Verification cases"; acceptance ranges of issue 3):
  cone      10-deg cone at M 1.96: surface Cp vs 0.1056 (2 %), shock angle vs 31.85 deg (0.5 deg)
  plate     2-D thin plate, pivot c/4, three modes through the whole pipeline vs linear theory
            (5 % each, closure under 1 %)
  galilean  constant plunge velocity w vs the steady body at alpha0 + atan(w/V), speed
            sqrt(V^2 + w^2): same dimensional moment within 0.5 %
  anf       ANF alpha 0, pitch, coarse / medium / fine: Cm_alpha in [-20.5, -15], damping sum in
            [-310, -240], Richardson extrapolation and grid convergence index
  anf_alpha ANF pitching at alpha0 20, 45, 85 deg, coarse: robustness (no reference numbers)
  flatplate_laminar, flatplate_m2, flatplate_sa
            viscous flat plates against Blasius, the M 2 similarity solution and the TMR's SA
            results (benchmarks/validate_viscous.py)
Each item writes its numbers, with their provenance (commit, date, machine load), to
docs/validation/results.json as it finishes (resumable; an item of other code is run again; --force
re-runs) and docs/validation.md is regenerated from them.
Usage: python benchmarks/validate.py [--only cone,plate,galilean,anf,anf_alpha,flatplate_laminar,...]
       [--plate-level coarse] [--plate-variants ,-t010,-thin075] [--anf-levels coarse,medium,fine]
       [--laminar-levels tiny,coarse,medium] [--m2-levels coarse,medium] [--sa-levels coarse,medium]
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from fosc.io import write_atomic
from fosc.verification import ANF_RANS_ALPHA0

import validate_viscous
from common import REPO, Store, case_setting, describe_provenance, fosc, run_case, say, start_record

RUNS = REPO / "validation-runs"
STORE = REPO / "docs" / "validation" / "results.json"
CASES = REPO / "cases"


def cone(store: Store, level: str) -> None:
    key = f"cone/{level}"
    if store.has(key):
        return
    from fosc.solver_adapters.bundled import cell_centroids, read_solution, read_surface
    from fosc.verification import CONE_M196, cone_shock_angle, cone_surface_cp

    study = RUNS / f"cone-{level}"
    say(f"cone, {level}")
    started = start_record()
    wall = fosc("run", "--case", str(CASES / "cone.toml"), "--mode", "steady", "--alpha", "0", "--level", level,
                "--study", str(study), log=study / "validate.log")
    case = study / "cases" / "steady_a0"
    info = json.loads((case / "case.json").read_text())
    mesh = Path(info["mesh"]["su2"])
    length = json.loads((mesh.parent / "mesh.json").read_text())["params"]["length"]
    cp = cone_surface_cp(read_surface(case), length)
    p_inf = info["flow"]["p"]
    shock = cone_shock_angle(cell_centroids(mesh), read_solution(case)[:, 4], p_inf, info["flow"]["mach"], length)
    rec = {"level": level, "cells": info["mesh"]["n_cells"], "surface_cp": cp, "shock_angle_deg": shock,
           "cp_error": cp / CONE_M196["surface_cp"] - 1, "shock_error_deg": shock - CONE_M196["shock_angle_deg"],
           "wall_s": wall}
    store.put(key, rec, started)
    say(f"  Cp {cp:.4f} ({100 * rec['cp_error']:+.2f} %), shock {shock:.2f} deg")


#: extra `fosc sweep` options per solver for the plate. OpenFOAM's default family is explicit
#: (rhoCentralDyMFoam, ~66 000 sub-steps per cycle on the tiny plate, 10-20 min per cycle and mode on
#: 2 cores): 2 cycles (fit over the second) at 100 steps per cycle, see docs/openfoam.md.
PLATE_SWEEP_OPTIONS = {"openfoam": ["--cycles", "2", "--steps-per-cycle", "100"]}


#: the plate at other thicknesses (tag, spec): linear theory has no thickness, the solver has, so the
#: thickness study separates the thickness effect (second order, linear in t/c) from discretisation error
PLATE_VARIANTS = {"": CASES / "plate.toml",
                  "-t010": REPO / "benchmarks" / "plate-t010.toml",
                  "-thin075": REPO / "benchmarks" / "plate-thin.toml"}


def plate(store: Store, level: str, solver: str = "bundled", tag: str = "") -> None:
    key = f"plate/{solver}/{level}{tag}"
    if store.has(key):
        return
    from fosc.history import read_history
    from fosc.verification import plate_theory

    spec_file = PLATE_VARIANTS[tag]
    study = RUNS / f"plate-{solver}-{level}{tag}"
    say(f"plate, {solver}, {level}{tag}: three modes")
    started = start_record()
    extra = PLATE_SWEEP_OPTIONS.get(solver, [])
    wall = fosc("sweep", "--case", str(spec_file), "--alphas", "0", "--modes", "pitch,plunge,flap",
                "--level", level, "--solver", solver, "--jobs", "1", *extra, "--study", str(study),
                log=study / "sweep.log")
    fosc("separate", str(study), log=study / "separate.log")
    row = pd.read_csv(study / "results" / "derivatives.csv").iloc[0]
    theory = plate_theory(1.96, 0.25)
    rec = {"level": level, "solver": solver, "wall_s": wall, "sweep_options": extra,
           "spec": str(spec_file.relative_to(REPO)), "thickness_ratio": plate_thickness(spec_file)}
    # solver wall time per mode from the histories (the sweep skips finished cases, so `wall` may be
    # only the separation of an earlier sweep's results)
    import datetime as dt

    for mode in ("pitch", "plunge", "flap"):
        a = read_history(study / "results" / f"{mode}_a0.h5").attrs
        rec[f"wall_s_{mode}"] = (dt.datetime.fromisoformat(str(a["finished"]).replace("Z", "+00:00"))
                                 - dt.datetime.fromisoformat(str(a["started"]).replace("Z", "+00:00"))).total_seconds()
    for name, col in (("Cm_alpha", "Cm_alpha_pitch"), ("Cmq", "Cmq"), ("Cm_alphadot", "Cm_alphadot"),
                      ("damping_sum", "damping_sum")):
        rec[name] = float(row[col])
        rec[name + "_error"] = float(row[col]) / theory[name] - 1
    rec["closure_damping"] = float(row["closure_damping"])
    rec["closure_Cm_alpha"] = float(row["closure_Cm_alpha"])
    store.put(key, rec, started)
    say("  " + ", ".join(f"{k} {rec[k]:.4f} ({100 * rec[k + '_error']:+.1f} %)" for k in theory if k + "_error" in rec))


def plate_thickness(spec_file: Path) -> float:
    from fosc.mesh.plate import Params
    from fosc.spec import load_spec

    return Params(**load_spec(spec_file).body.params).thickness_ratio


def busemann_cm_alpha(mach: float, h: float, tau: float, gamma: float = 1.4) -> float:
    """Steady Cm_alpha of a symmetric double wedge (thickness ratio tau) to second order (Busemann).

    Cp = C1 theta + C2 theta^2 on each face; the theta^2 cross term 2 theta_thickness alpha cancels in
    the normal force but not in the moment: Cm_alpha = (4/beta)(h - 1/2) + C2 tau, for any pivot h.
    """
    return 4 / math.sqrt(mach**2 - 1.0) * (h - 0.5) + busemann_c2(mach, gamma) * tau


def busemann_c2(mach: float, gamma: float = 1.4) -> float:
    """Busemann's second-order coefficient C2 of Cp = C1 theta + C2 theta^2."""
    b2 = mach**2 - 1.0
    return ((gamma + 1) * mach**4 - 4 * b2) / (2 * b2**2)


def galilean(store: Store, level: str, w_over_v: float = 0.05) -> None:
    """docs/reference.md, verification case 4: constant plunge velocity w vs the steady body at alpha0 + atan(w/V)."""
    key = f"galilean/{level}"
    if store.has(key):
        return
    from fosc.verification import galilean_check

    say(f"galilean check, plate {level}, w/V = {w_over_v}")
    started = start_record()
    rec = galilean_check(CASES / "plate.toml", level, RUNS / f"galilean-{level}", w_over_v,
                         settings={"inner_max_iter": 60, "inner_tol": 1e-5})
    store.put(key, rec, started)
    say(f"  moment ratio - 1 = {rec['relative_difference']:+.2e}")


def inner_convergence(h) -> dict:
    """Mean inner iterations per time step and the share of steps that stopped at inner_max_iter."""
    its = h.data["inner_iters"].to_numpy()
    cap = int(case_setting(h, "inner_max_iter"))
    return {"inner_iters_mean": float(its.mean()), "inner_capped_fraction": float((its >= cap).mean())}


def anf_pitch(study: Path, level: str, alpha: float, steps: int, cycles: int):
    """`fosc run` of the ANF pitching at alpha0 into `study`; returns (wall time, history, fit)."""
    from fosc.fit import fit_case

    say(f"ANF alpha {alpha:g} pitch, {level}, {steps} steps/cycle x {cycles} cycles")
    wall, h = run_case(str(CASES / "anf.toml"), "pitch", alpha, level, study, "--steps-per-cycle", str(steps),
                       "--cycles", str(cycles))
    return wall, h, fit_case(h)


def anf(store: Store, levels=("coarse", "medium", "fine"), steps: int = 50, cycles: int = 2) -> None:
    for level in levels:
        key = f"anf/{level}/s{steps}c{cycles}"
        if store.has(key):
            continue
        started = start_record()
        wall, h, fit = anf_pitch(RUNS / f"anf-{level}-s{steps}c{cycles}", level, 0.0, steps, cycles)
        rec = {"level": level, "cells": int(h.attrs["mesh_cells"]), "Cm_alpha": fit.coefficients["Cm_alpha"],
               "damping_sum": fit.coefficients["damping_sum"], "Cm0": fit.coefficients["Cm0"],
               "CN_alpha": fit.coefficients.get("CN_alpha"),
               "wall_s": wall, "steps_per_cycle": steps, "cycles": cycles, **inner_convergence(h)}
        store.put(key, rec, started)
        say(f"  Cm_alpha {rec['Cm_alpha']:.3f}, damping sum {rec['damping_sum']:.1f}, {wall:.0f} s")


def anf_alpha(store: Store, alphas=(20.0, 45.0, 85.0), level: str = "coarse", steps: int = 50, cycles: int = 2) -> None:
    """Robustness beyond the reference point: the ANF pitching at high alpha0 (no published reference
    here; the numbers show that the steady start and the dual time stepping hold there)."""
    for a in alphas:
        key = f"anf_alpha/{level}/a{a:g}/s{steps}c{cycles}"
        if store.has(key):
            continue
        rec = {"level": level, "alpha_deg": a, "steps_per_cycle": steps, "cycles": cycles}
        started = start_record()
        try:
            rec["wall_s"], h, fit = anf_pitch(RUNS / f"anf-{level}-a{a:g}-s{steps}c{cycles}", level, a, steps, cycles)
        except RuntimeError as exc:
            rec["error"] = str(exc)[-1500:]
            store.put(key, rec, started)
            say(f"  FAILED: {exc}")
            continue
        rec.update(cells=int(h.attrs["mesh_cells"]), Cm0=fit.coefficients["Cm0"], Cm_alpha=fit.coefficients["Cm_alpha"],
                   damping_sum=fit.coefficients["damping_sum"], r2=fit.r2, **inner_convergence(h))
        store.put(key, rec, started)
        say(f"  Cm0 {rec['Cm0']:.3f}, Cm_alpha {rec['Cm_alpha']:.3f}, damping sum {rec['damping_sum']:.1f}, {rec['wall_s']:.0f} s")


def richardson(h: list[float], f: list[float]) -> dict:
    """Three grids, representative sizes h (fine first): observed order, extrapolated value, GCI (Roache, Fs 1.25)."""
    (h1, h2, h3), (f1, f2, f3) = h, f
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = f2 - f1, f3 - f2
    s = np.sign(e32 / e21) if e21 != 0 else 1.0
    p = 1.0
    for _ in range(50):  # fixed point for unequal refinement ratios (Celik et al. 2008)
        q = math.log((r21**p - s) / (r32**p - s))
        p = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
    f_ext = (r21**p * f1 - f2) / (r21**p - 1)
    gci = 1.25 * abs((f1 - f2) / f1) / (r21**p - 1)
    return {"order": p, "extrapolated": f_ext, "gci_fine": gci, "monotone": bool(s > 0)}


def thickness_study(rows: list[dict], th: dict, level: str = "coarse") -> list[str]:
    """The thickness effect: Busemann's second-order steady Cm_alpha, and each derivative fitted
    linearly in t/c over the thicknesses run, its t/c -> 0 intercept against linear theory."""
    rows = [v for v in rows if "thickness_ratio" in v]
    if len(rows) < 2:
        return []
    tau = np.array([v["thickness_ratio"] for v in rows])
    L = [f"Thickness study (bundled, {level} mesh). Second-order (Busemann) theory adds C2 t/c to the steady",
         f"Cm_alpha of the double wedge (C2 = {busemann_c2(1.96):.3f} at M 1.96); the linear theory of the acceptance test has",
         "no thickness, so part of the error above is physics, not discretisation:", "",
         "| t/c | Cm_alpha, Busemann 2nd order | Cm_alpha, fosc | difference |", "|---|---|---|---|"]
    for v in sorted(rows, key=lambda v: v["thickness_ratio"]):
        b = busemann_cm_alpha(1.96, 0.25, v["thickness_ratio"])
        L.append(f"| {100 * v['thickness_ratio']:.2f} % | {b:.4f} | {v['Cm_alpha']:.4f} | {100 * (v['Cm_alpha'] / b - 1):+.2f} % |")
    L += ["", f"Each derivative fitted as a + b t/c over t/c = {', '.join(f'{100 * t:.2f} %' for t in sorted(tau))}; "
          "the intercept a is the zero-thickness value that linear theory describes:", "",
          "| derivative | linear theory | intercept a (t/c -> 0) | error | slope b |", "|---|---|---|---|---|"]
    for name in ("Cm_alpha", "Cmq", "Cm_alphadot", "damping_sum"):
        b, a = np.polyfit(tau, [v[name] for v in rows], 1)
        L.append(f"| {name} | {th[name]:.4f} | {a:.4f} | {100 * (a / th[name] - 1):+.2f} % | {b:.3f} |")
    return L + [""]


def write_report(store: Store) -> Path:
    from fosc.verification import plate_theory

    L = ["# Validation of the bundled solver", "",
         "Produced by `make validate` (benchmarks/validate.py); raw numbers in [validation/results.json](validation/results.json).", ""]
    cones = [v for k, v in sorted(store.data.items()) if k.startswith("cone/")]
    if cones:
        L += ["## 10-deg cone, M 1.96 (Taylor-Maccoll: Cp 0.1056, shock 31.85 deg)", "",
              "| mesh | cells | surface Cp | error | shock angle [deg] | error [deg] |", "|---|---|---|---|---|---|"]
        L += [f"| {v['level']} | {v['cells']} | {v['surface_cp']:.4f} | {100 * v['cp_error']:+.2f} % | {v['shock_angle_deg']:.2f} | {v['shock_error_deg']:+.2f} |" for v in cones]
        L += ["", describe_provenance(cones), ""]
    plates = [v for k, v in sorted(store.data.items()) if k.startswith("plate/")]
    if plates:
        th = plate_theory(1.96, 0.25)
        L += ["## 2-D thin plate (symmetric double wedge), M 1.96, pivot c/4, A 0.5 deg, k 0.05", "",
              "Linear theory (docs/reference.md, verification case 1) against the whole fosc pipeline (three modes, fit, separation);",
              "errors relative to linear theory, which has no thickness.", "",
              "| solver | mesh | t/c | Cm_alpha | Cmq | Cm_alphadot | Cmq + Cm_alphadot | closure (damping) |",
              "|---|---|---|---|---|---|---|---|",
              f"| linear theory | — | 0 | {th['Cm_alpha']:.4f} | {th['Cmq']:.4f} | {th['Cm_alphadot']:.4f} | {th['damping_sum']:.4f} | 0 |"]
        for v in sorted(plates, key=lambda v: (v["solver"], -v.get("thickness_ratio", 0.015))):
            cell = lambda n: f"{v[n]:.4f} ({100 * v[n + '_error']:+.1f} %)"  # noqa: E731
            L.append(f"| {v['solver']} | {v['level']} | {100 * v.get('thickness_ratio', 0.015):.2f} % | {cell('Cm_alpha')} "
                     f"| {cell('Cmq')} | {cell('Cm_alphadot')} | {cell('damping_sum')} | {100 * v['closure_damping']:+.2f} % |")
        L += ["", describe_provenance(plates), ""]
        for level in ("coarse", "medium", "fine"):
            L += thickness_study([v for v in plates if v["solver"] == "bundled" and v["level"] == level], th, level)
    gal = [v for k, v in sorted(store.data.items()) if k.startswith("galilean/")]
    if gal:
        L += ["## Galilean check (docs/reference.md, verification case 4), plate", "",
              "| mesh | w/V | moment, plunging at w | moment, steady at alpha0 + atan(w/V) | difference |", "|---|---|---|---|---|"]
        L += [f"| {v['level']} | {v['w_over_V']} | {v['M_moving']:.6g} | {v['M_steady']:.6g} | {100 * v['relative_difference']:+.3f} % |" for v in gal]
        L += ["", describe_provenance(gal), ""]
    anfs = sorted((v for k, v in store.data.items() if k.startswith("anf/")), key=lambda v: -v["cells"])
    if anfs:
        L += ["## ANF, alpha 0, M 1.96, pivot 6.1 d, pitching (inviscid)", "",
              f"Reference: transient RANS Cm_alpha {ANF_RANS_ALPHA0['Cm_alpha']}, damping sum {ANF_RANS_ALPHA0['damping_sum']}; "
              "range Cm_alpha about -18.8 (docs/reference.md, ANF reference values).",
              "Acceptance (issue 3): Cm_alpha in [-20.5, -15.0], damping sum in [-310, -240] on the medium mesh.", "",
              "| mesh | cells | steps/cycle x cycles | Cm_alpha | Cmq + Cm_alphadot | inner its/step (share at the cap) | wall [s] |",
              "|---|---|---|---|---|---|---|"]
        L += [f"| {v['level']} | {v['cells']} | {v['steps_per_cycle']} x {v['cycles']} | {v['Cm_alpha']:.3f} | {v['damping_sum']:.1f} "
              f"| {v.get('inner_iters_mean', float('nan')):.1f} ({100 * v.get('inner_capped_fraction', float('nan')):.0f} %) | {v['wall_s']:.0f} |"
              for v in anfs]
        three = {v["level"]: v for v in anfs}
        if all(l in three for l in ("coarse", "medium", "fine")):
            h = [three[l]["cells"] ** (-1 / 3) for l in ("fine", "medium", "coarse")]
            for q in ("damping_sum", "Cm_alpha"):
                try:
                    vals = [three[l][q] for l in ("fine", "medium", "coarse")]
                    r = richardson(h, vals)
                    spread = (max(vals) - min(vals)) / abs(vals[0])
                    L.append(f"\n{q}: observed order {r['order']:.2f}, Richardson-extrapolated {r['extrapolated']:.2f}, "
                             f"GCI(fine) {100 * r['gci_fine']:.2f} %" + (
                                 "." if r["monotone"] else
                                 f" — but the convergence is oscillatory, so the observed order and the GCI are not "
                                 f"reliable; the honest band is the spread of the three levels, {100 * spread:.2f} % of the fine value."))
                except (ValueError, ZeroDivisionError) as exc:
                    L.append(f"\n{q}: Richardson extrapolation not possible ({exc}).")
        L += ["", describe_provenance(anfs), ""]
    hi = sorted((v for k, v in store.data.items() if k.startswith("anf_alpha/")), key=lambda v: v["alpha_deg"])
    if hi:
        L += ["## ANF at high alpha0, pitching (robustness; no reference numbers here)", "",
              "| alpha0 [deg] | mesh | steps/cycle x cycles | Cm0 | Cm_alpha | Cmq + Cm_alphadot | R^2 | inner its/step | wall [s] |",
              "|---|---|---|---|---|---|---|---|---|"]
        for v in hi:
            if "error" in v:
                L.append(f"| {v['alpha_deg']:g} | {v['level']} | {v['steps_per_cycle']} x {v['cycles']} | failed: "
                         f"{v['error'].splitlines()[-1][:120]} | | | | | |")
            else:
                L.append(f"| {v['alpha_deg']:g} | {v['level']} | {v['steps_per_cycle']} x {v['cycles']} | {v['Cm0']:.3f} "
                         f"| {v['Cm_alpha']:.3f} | {v['damping_sum']:.1f} | {v['r2']:.5f} | {v['inner_iters_mean']:.1f} | {v['wall_s']:.0f} |")
        L += ["", describe_provenance(hi), ""]
    L += validate_viscous.report_lines(store)
    out = REPO / "docs" / "validation.md"
    write_atomic(out, "\n".join(L) + "\n")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="cone,plate,galilean,anf,anf_alpha,flatplate_laminar,flatplate_m2,flatplate_sa")
    ap.add_argument("--plate-level", default="coarse")
    ap.add_argument("--plate-solvers", default="bundled", help="comma list: bundled,openfoam")
    ap.add_argument("--plate-variants", default=",-t010,-thin075", help="comma list of PLATE_VARIANTS tags, e.g. ,-t010,-thin075")
    ap.add_argument("--cone-level", default="medium")
    ap.add_argument("--anf-levels", default="coarse,medium,fine")
    ap.add_argument("--laminar-levels", default="tiny,coarse,medium")
    ap.add_argument("--m2-levels", default="coarse,medium")
    ap.add_argument("--sa-levels", default="coarse,medium")
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args()
    store = Store(STORE, force=args.force)
    only = args.only.split(",")
    steps = [("cone", lambda: cone(store, args.cone_level)),
             ("plate", lambda: [plate(store, args.plate_level, s, t) for s in args.plate_solvers.split(",")
                                for t in args.plate_variants.split(",")]),
             ("galilean", lambda: galilean(store, "coarse")),
             ("anf", lambda: anf(store, tuple(args.anf_levels.split(",")))),
             ("anf_alpha", lambda: anf_alpha(store)),
             ("flatplate_laminar", lambda: [validate_viscous.flatplate_laminar(store, lv)
                                            for lv in args.laminar_levels.split(",")]),
             ("flatplate_m2", lambda: [validate_viscous.flatplate_m2(store, lv) for lv in args.m2_levels.split(",")]),
             ("flatplate_sa", lambda: [validate_viscous.flatplate_sa(store, lv) for lv in args.sa_levels.split(",")])]
    for name, fn in steps:
        if name in only:
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - keep the other items going, say what failed
                say(f"{name} FAILED: {exc}")
            write_report(store)
    say(f"wrote {write_report(store)}")


if __name__ == "__main__":
    main()
