"""The fast-path items of `make bench` (benchmarks/bench.py): the steady start and the linearised
frequency domain (docs/lfd.md) on the ANF at alpha 0, as a user runs them.

  steady/<level>  `fosc run --mode steady --alpha 0 --level L --threads 2`: wall time, iterations,
                  how it stopped (converged / settled / unsteady), the forces at the end
  lfd/<level>     `fosc sweep --alphas 0 --modes pitch,plunge,flap --method lfd --threads 2`, then the
                  derivatives of each mode: wall time of the whole command (meshing included: the
                  study is new), the steady start, GMRES iterations per mode
  inner/<level>   `fosc run --mode pitch --alpha 0 --threads 2` with the spec's protocol (50 steps per
                  cycle): inner iterations per physical step (median, mean, steps at inner_max_iter,
                  of all steps and of the fitted ones), the derivatives, wall time
"""
from __future__ import annotations

import json
import time

from common import REPO, Store, case_setting, describe_provenance, fosc, run_case, say, start_record

RUNS = REPO / "bench-runs"
ANF = str(REPO / "cases" / "anf.toml")
LFD_MODES = ("pitch", "plunge", "flap")


def _fresh(study):
    """A new study directory for a measurement that must include its own meshing and start."""
    import shutil

    shutil.rmtree(study, ignore_errors=True)
    return study


def _run_alpha0(study, mode: str, level: str):
    """`fosc run --mode <mode> --alpha 0 --threads 2` of the ANF in a new study, as a user runs it, the
    mesh built beforehand (not timed): (start record, wall time, history)."""
    fosc("mesh", "--case", ANF, "--level", level, "--study", str(_fresh(study)))
    started = start_record()
    wall, h = run_case(ANF, mode, 0.0, level, study, log_name="bench.log")
    return started, wall, h


def steady_start(store: Store, level: str) -> None:
    key = f"steady/{level}"
    if store.has(key):
        return
    study = RUNS / f"steady-{level}"
    say(f"steady start: ANF {level}, alpha 0")
    started, wall, h = _run_alpha0(study, "steady", level)
    last = h.data.iloc[-1]
    status = json.loads((study / "cases" / "steady_a0" / "steady.json").read_text())
    rec = {"level": level, "cli_wall_s": wall, "status": status["status"], "iterations": int(status["iterations"]),
           "residual_drop": float(status["residual_drop"]), "force_spread": float(status["force_spread"]),
           "CA": float(last["CA"]), "CN": float(last["CN"]), "Cm": float(last["Cm"])}
    store.put(key, rec, started)
    say(f"  {rec['status']} after {rec['iterations']} iterations, {wall:.0f} s")


def lfd_three_modes(store: Store, level: str) -> None:
    key = f"lfd/{level}"
    if store.has(key):
        return
    from fosc.history import read_history
    from fosc.separate import separate

    study = _fresh(RUNS / f"lfd-{level}")
    say(f"LFD: ANF {level}, alpha 0, {', '.join(LFD_MODES)}")
    started = start_record()
    t0 = time.perf_counter()
    fosc("sweep", "--case", ANF, "--level", level, "--alphas", "0", "--modes", ",".join(LFD_MODES), "--method",
         "lfd", "--threads", "2", "--study", str(study), log=study.parent / f"lfd-{level}.log")
    wall = time.perf_counter() - t0
    res = separate(study / "results", write=False)
    row = res.table.iloc[0]
    modes = {}
    for m in LFD_MODES:
        h = read_history(study / "results" / f"{m}_a0.h5")
        modes[m] = {"gmres_iters": int(h.data["gmres_iters"].iloc[0]), "lfd_status": str(h.attrs["lfd_status"]),
                    "linear_residual": float(h.data["linear_residual"].iloc[0]),
                    "composed_from": str(h.attrs.get("lfd_composed_from", ""))}
    h = read_history(study / "results" / "pitch_a0.h5")
    rec = {"level": level, "cli_wall_s": wall, "steady_status": str(h.attrs["steady_status"]),
           "steady_iterations": int(h.attrs["steady_iters"]), "modes": modes,
           **{c: float(row[c]) for c in ("Cm_alpha_pitch", "Cm_alpha_plunge", "damping_sum", "Cmq", "Cm_alphadot")}}
    store.put(key, rec, started)
    say(f"  {wall:.0f} s; damping sum {rec['damping_sum']:.2f}, Cm_alpha {rec['Cm_alpha_pitch']:.3f}")


def time_domain_inner(store: Store, level: str) -> None:
    """Issue 8's inner-iteration item: the pitching case at alpha 0 as a user runs it."""
    key = f"inner/{level}"
    if store.has(key):
        return
    import numpy as np

    from fosc.fit import fit_case

    say(f"time domain: ANF {level}, alpha 0, pitching, the spec's protocol")
    started, wall, h = _run_alpha0(RUNS / f"inner-td-{level}", "pitch", level)
    fit = fit_case(h)
    its = h.data["inner_iters"].to_numpy()
    t = h.data["time"].to_numpy()
    fitted = its[(t >= fit.t_start) & (t <= fit.t_end)]
    cap = int(case_setting(h, "inner_max_iter"))
    rec = {"level": level, "cli_wall_s": wall, "steps": int(len(its)), "inner_median": float(np.median(its)),
           "inner_mean": float(its.mean()), "at_cap": int((its >= cap).sum()), "fitted_steps": int(len(fitted)),
           "fitted_median": float(np.median(fitted)), "fitted_at_cap": int((fitted >= cap).sum()),
           "inner_force_tol": float(case_setting(h, "inner_force_tol")),
           "Cm_alpha": float(fit.coefficients["Cm_alpha"]), "damping_sum": float(fit.coefficients["damping_sum"])}
    store.put(key, rec, started)
    say(f"  median {rec['inner_median']:.0f} inner iterations, {rec['at_cap']} at the cap, {wall:.0f} s")


def report_lines(store: Store) -> list[str]:
    lines = []
    steady = [v for k, v in sorted(store.data.items()) if k.startswith("steady/")]
    if steady:
        lines += ["## Steady start: ANF, alpha 0, 2 threads", "",
                  "Command: `fosc run --mode steady --alpha 0 --level L --threads 2` (mesh built beforehand, not timed; "
                  "`python benchmarks/bench.py --only fast`).", "",
                  "| mesh | stopped | iterations | residual drop | force spread | CA | Cm | wall [s] |",
                  "|---|---|---|---|---|---|---|---|"]
        lines += [f"| ANF {v['level']} | {v['status']} | {v['iterations']} | {v['residual_drop']:.2e} | "
                  f"{v['force_spread']:.2e} | {v['CA']:.5f} | {v['Cm']:.5f} | {v['cli_wall_s']:.0f} |" for v in steady]
        lines += ["", describe_provenance(steady), ""]
    lfd = [v for k, v in sorted(store.data.items()) if k.startswith("lfd/")]
    if lfd:
        lines += ["## Linearised frequency domain: ANF, alpha 0, three modes, 2 threads", "",
                  "Command: `fosc sweep --alphas 0 --modes pitch,plunge,flap --method lfd --level L --threads 2` in a new "
                  "study (meshing included), docs/lfd.md.", "",
                  "| mesh | steady start | GMRES iterations (pitch / plunge / flap) | Cm_alpha | damping sum | Cmq | "
                  "Cm_alphadot | wall [s] |", "|---|---|---|---|---|---|---|---|"]
        for v in lfd:
            its = " / ".join(f"{v['modes'][m]['gmres_iters']}" + (f" ({v['modes'][m]['composed_from']})"
                                                                if v["modes"][m]["composed_from"] else "")
                             for m in LFD_MODES)  # the store's JSON sorts the keys
            lines.append(f"| ANF {v['level']} | {v['steady_status']} after {v['steady_iterations']} | {its} | "
                         f"{v['Cm_alpha_pitch']:.3f} | {v['damping_sum']:.2f} | {v['Cmq']:.2f} | {v['Cm_alphadot']:.3f} | "
                         f"{v['cli_wall_s']:.0f} |")
        lines += ["", describe_provenance(lfd), ""]
    inner = [v for k, v in sorted(store.data.items()) if k.startswith("inner/")]
    if inner:
        lines += ["## Inner iterations per physical step: ANF, alpha 0, pitching, 2 threads", "",
                  "Command: `fosc run --mode pitch --alpha 0 --level L --threads 2` (the spec's 50 steps per cycle; mesh "
                  "built beforehand, not timed). Issue 8 asks for a median of at most 8 on medium, none at the cap.", "",
                  "| mesh | steps | median (mean) | at the cap | fitted steps: median, at the cap | inner_force_tol | "
                  "Cm_alpha | damping sum | wall [s] |", "|---|---|---|---|---|---|---|---|---|"]
        lines += [f"| ANF {v['level']} | {v['steps']} | {v['inner_median']:.0f} ({v['inner_mean']:.1f}) | {v['at_cap']} | "
                  f"{v['fitted_median']:.0f}, {v['fitted_at_cap']} of {v['fitted_steps']} | {v['inner_force_tol']:g} | "
                  f"{v['Cm_alpha']:.3f} | {v['damping_sum']:.2f} | {v['cli_wall_s']:.0f} |" for v in inner]
        lines += ["", describe_provenance(inner), ""]
    return lines
