"""`make bench`: speed and memory of the bundled solver (and OpenFOAM on the same mesh).

1. residual throughput of the second-order scheme on ANF meshes of 10^4..10^6 cells, and the
   rate of real inner iterations (a short dual-time run, timed by the solver);
2. time to answer: ANF alpha 0 pitching, the cheapest time resolution whose damping sum is
   within 1 % of the fully resolved one (200 steps per cycle, 3 cycles, as the reference work);
3. peak memory per cell;
4. (issue 4) OpenFOAM on the same coarse mesh, same case: wall time and damping sum, as ratios;
5. the fast path (benchmarks/bench_fast.py): the steady start, the LFD's three modes, and the inner
   iterations per physical step of the alpha-0 pitching case.

Results accumulate in docs/bench/results.json, each with its provenance (commit, date, machine
load at start and end; benchmarks/common.py): a record of other code is measured again, not
reused. They are written up in docs/performance.md. Usage: python benchmarks/bench.py [--only throughput|tta|openfoam|fast] [--force]
"""
from __future__ import annotations

import argparse
import re
import subprocess
from pathlib import Path

import numpy as np

from fosc.io import write_atomic
from fosc.layout import Study
from fosc.names import MESH_LEVELS, case_name

from common import REPO, Store, describe_provenance, fosc, say, start_record
import bench_fast

RUNS = REPO / "bench-runs"
STORE = REPO / "docs" / "bench" / "results.json"
RETIMED = REPO / "docs" / "bench" / "retimed-against-d6bcdbf.md"  # hand-timed, copied into the report
#: the RANS ANF medium pitching case (issue 10), timed by hand: one run takes hours on 2 cores, more
#: than a `make bench` can hold; copied into the report as written (docs/rans.md, section 10)
RANS_MEDIUM = REPO / "docs" / "bench" / "rans-medium.md"
ANF = str(REPO / "cases" / "anf.toml")
#: the case every timing here runs: the ANF pitching at alpha 0
PITCH_CASE = case_name("pitch", 0.0)
TTA_SETTINGS = [(200, 3), (100, 3), (50, 3), (50, 2), (25, 2), (16, 2)]  # (steps per cycle, cycles)


def solver_exe() -> Path:
    from fosc.solver_adapters.bundled import solver_binary

    return solver_binary()


def anf_mesh(level: str):
    from fosc.mesh import build_mesh

    return build_mesh("anf", {}, level, RUNS)


def throughput(store: Store, levels=MESH_LEVELS) -> None:
    for level in levels:
        for threads in (1, 2):
            key = f"throughput/{level}/t{threads}"
            if store.has(key):
                continue
            try:
                mesh = anf_mesh(level)
            except Exception as exc:  # noqa: BLE001 - a level the mesh module lacks
                say(f"skip {level}: {exc}")
                break
            n = 20 if mesh.n_cells < 2e5 else 5
            say(f"throughput {level} ({mesh.n_cells} cells), {threads} thread(s)")
            started = start_record()
            study = RUNS / f"inner-{level}-t{threads}"
            inner = inner_iterations(study, mesh, level, threads)
            # the operator costs on the solver.cfg fosc rendered for that case (the bench has no
            # settings of its own: BundledSettings' defaults, the case's flow and boundaries)
            case_dir = study / "cases" / PITCH_CASE
            out = subprocess.run([str(solver_exe()), "--bench", str(n), "solver.cfg", "--threads", str(threads)],
                                 cwd=case_dir, capture_output=True, text=True, check=True).stdout
            rec = {k: float(v) for k, v in re.findall(r"^(\w+) ([-+0-9.eE]+)$", out, re.M)}
            # the solver's own "inner iteration" figure is a residual + LU-SGS sweep without the
            # update and the dual-time terms; the real one is timed in the run above
            rec.pop("inner_iterations_per_second", None)
            rec["level"] = level
            rec.update(inner)
            store.put(key, rec, started)


#: a real dual-time run that takes exactly INNER_ITERS inner iterations at each of INNER_STEPS steps
INNER_STEPS, INNER_ITERS = 8, 10


def inner_iterations(study: Path, mesh, level: str, threads: int, case: str = ANF) -> dict:
    """Real inner iterations per second: a pitching run of INNER_STEPS time steps with exactly
    INNER_ITERS inner iterations each (inner_tol far below reach), timed by the solver itself
    ("time-accurate phase: N steps, I inner iterations per step, S s" in solver.log: the steady
    start and the mesh reading are not counted; everything a time step does is)."""
    from fosc.case import run_case
    from fosc.spec import apply_overrides, load_spec, validate_spec

    spec = apply_overrides(load_spec(case), mode="pitch", alpha=0.0, level=level, cycles=1,
                           steps_per_cycle=INNER_STEPS, transient_cycles=0)
    data = spec.to_dict()
    # the steady start runs as in a real case (it is not timed): 10 inner iterations at the inner CFL
    # from a barely started field diverged on the medium mesh at step 8
    data["solver"]["settings"].update(inner_max_iter=INNER_ITERS, inner_tol=1e-12)
    spec = validate_spec(data, source=spec.source)
    out = run_case(spec, "pitch", 0.0, study, threads=threads, force=True, mesh=mesh)
    log = (study / "cases" / out.name / "solver.log").read_text()
    m = re.search(r"time-accurate phase: (\d+) steps, ([0-9.]+) inner iterations per step, ([0-9.]+) s", log)
    cells = int(re.search(r"fosc-solver \S+: (\d+) cells", log).group(1))
    steps, per_step, seconds = int(m.group(1)), float(m.group(2)), float(m.group(3))
    return {"inner_run_steps": steps, "inner_run_iterations_per_step": per_step, "inner_run_seconds": seconds,
            "inner_iterations_per_second": cells * steps * per_step / seconds if seconds > 0 else float("nan")}


def _damping(history: Path) -> dict:
    from fosc.fit import fit_case
    from fosc.history import read_history

    h = read_history(history)
    fit = fit_case(h)
    import datetime as dt

    wall = (dt.datetime.fromisoformat(h.attrs["finished"]) - dt.datetime.fromisoformat(h.attrs["started"])).total_seconds()
    return {"damping_sum": fit.coefficients["damping_sum"], "Cm_alpha": fit.coefficients["Cm_alpha"],
            "wall_s": wall, "r2": fit.r2}


def _run_pitch(spec: str, level: str, solver: str, study: Path, log: Path, *extra: str) -> float | str:
    """`fosc run` of the alpha-0 pitching case, as a user runs it: the wall time, or the error text."""
    try:
        return fosc("run", "--case", spec, "--mode", "pitch", "--alpha", "0", "--level", level, "--solver", solver,
                    "--threads", "2", "--study", str(study), *extra, log=log)
    except RuntimeError as exc:
        say(f"failed: {exc}")
        return str(exc)[-2000:]


def time_to_answer(store: Store, level: str, solver: str = "bundled", settings=TTA_SETTINGS) -> None:
    for steps, cycles in settings:
        key = f"tta/{solver}/{level}/s{steps}c{cycles}"
        if store.has(key):
            continue
        study = RUNS / f"tta-{solver}-{level}-s{steps}c{cycles}"
        say(f"time to answer: {solver} {level} {steps} steps/cycle x {cycles} cycles")
        started = start_record()
        wall = _run_pitch(ANF, level, solver, study, study / "bench.log",
                          "--steps-per-cycle", str(steps), "--cycles", str(cycles))
        if isinstance(wall, str):
            store.put(key, {"error": wall}, started)
            continue
        rec = _damping(Study(study).history_path(PITCH_CASE))
        rec.update(steps_per_cycle=steps, cycles=cycles, cli_wall_s=wall)
        store.put(key, rec, started)
        say(f"  damping sum {rec['damping_sum']:.2f}, Cm_alpha {rec['Cm_alpha']:.3f}, {rec['wall_s']:.0f} s")


OPENFOAM_SPEC = str(REPO / "cases" / "anf-openfoam.toml")


def compare_openfoam(store: Store, level: str = "coarse") -> None:
    """Issue 4: the same case (cases/anf-openfoam.toml: pitch, alpha 0, 200 steps x 1 cycle fitted
    whole from the steady state) with both solvers on the same mesh, one after the other.

    An interrupted OpenFOAM run resumes from its checkpoint when this is run again; the record then
    says `resumed` and its wall time is the sum of the solver clock times in the logs."""
    for solver in ("bundled", "openfoam"):
        key = f"compare/{level}/{solver}"
        if store.has(key):
            continue
        study = RUNS / f"compare-{level}"
        say(f"OpenFOAM comparison: {solver}, ANF {level}, {OPENFOAM_SPEC}")
        started = start_record()
        wall = _run_pitch(OPENFOAM_SPEC, level, solver, study / solver, study / f"{solver}-bench.log")
        if isinstance(wall, str):  # not stored: the next run resumes the case
            continue
        rec = _damping(Study(study / solver).history_path(PITCH_CASE))
        case = Study(study / solver).case_dir(PITCH_CASE)
        log = case / "motion.log"
        resumed = log.exists() and "fosc: resuming" in log.read_text(errors="replace")
        rec.update(solver=solver, level=level, cli_wall_s=wall, resumed=resumed)
        if solver == "openfoam":
            logged_wall, logged_cpu = logged_times(case)
            rec.update(logged_wall_s=logged_wall, logged_cpu_s=logged_cpu)
            if resumed:  # the history's start/finish stamps cover the last segment only
                rec.update(last_segment_wall_s=rec["wall_s"], wall_s=logged_wall)
        store.put(key, rec, started)
        say(f"  damping sum {rec['damping_sum']:.2f}, Cm_alpha {rec['Cm_alpha']:.3f}, {rec['wall_s']:.0f} s")


def logged_times(case: Path) -> tuple[float, float]:
    """(wall, CPU) of an OpenFOAM case run in segments: the last ClockTime / ExecutionTime (master
    rank) of every solver run in init.log and motion.log, plus the bundled steady start's time (mesh
    conversion not counted). The CPU sum is what a dedicated machine would take: it leaves out the
    time the solver was paused or descheduled by other work."""
    wall = cpu = 0.0
    for name in ("init.log", "motion.log"):
        f = case / name
        if not f.exists():
            continue
        for segment in re.split(r"^\$ ", f.read_text(errors="replace"), flags=re.M):
            clocks = re.findall(r"ExecutionTime = ([0-9.]+) s\s+ClockTime = ([0-9.]+) s", segment)
            if clocks:
                cpu, wall = cpu + float(clocks[-1][0]), wall + float(clocks[-1][1])
    solver_log = case / "bundled-start" / "solver.log"
    if solver_log.exists():
        m = re.search(r"steady phase: .*?, ([0-9.]+) s", solver_log.read_text())
        if m:
            wall, cpu = wall + float(m.group(1)), cpu + float(m.group(1))
    return wall, cpu


WINDOWS = (0.5, 0.6, 0.75, 0.9, 1.0)  # fractions of the cycle from the start of the oscillation


def _window_fits(t, theta, theta_dot, cm, period: float, scale: float) -> dict[str, dict[str, float]]:
    """Pitching fit Cm = Cm0 + Cm_alpha theta + (Cmq + Cm_alphadot) theta_dot L/(2V) over [0, w T]."""
    out = {}
    for w in WINDOWS:
        sel = t < w * period * (1 - 1e-6)  # [0, w T) as fosc.fit takes whole cycles
        if sel.sum() < 10 or t[-1] < w * period * (1 - 1e-6) - (t[1] - t[0]):
            continue
        X = np.column_stack([np.ones(sel.sum()), theta[sel], theta_dot[sel] * scale])
        beta = np.linalg.lstsq(X, cm[sel], rcond=None)[0]
        # the same with a linear drift of Cm0 in time: over part of a cycle a drift (a start not
        # quite steady) projects onto theta_dot, over whole cycles it does not
        Xd = np.column_stack([X, t[sel] / period])
        bd = np.linalg.lstsq(Xd, cm[sel], rcond=None)[0]
        out[f"{w:g}"] = {"Cm0": float(beta[0]), "Cm_alpha": float(beta[1]), "damping_sum": float(beta[2]),
                         "Cm_alpha_drift": float(bd[1]), "damping_sum_drift": float(bd[2]),
                         "drift_per_cycle": float(bd[3])}
    return out


def window_comparison(store: Store, level: str = "coarse") -> None:
    """Both solvers fitted over the same part of the cycle, from the bundled history and from the
    OpenFOAM force output as far as it has got (the OpenFOAM run may still be going or stopped)."""
    from fosc.case import build_case_mesh, make_job, prepare_spec
    from fosc.history import read_history
    from fosc.solver_adapters.openfoam import OpenFOAMAdapter
    from fosc.spec import apply_overrides, load_spec

    started = start_record()
    study = RUNS / f"compare-{level}"
    h = read_history(Study(study / "bundled").history_path(PITCH_CASE))
    period, scale = 2 * np.pi / h.attrs["omega"], h.attrs["reference_length"] / (2 * h.attrs["velocity"])
    d = h.data
    rec = {"bundled": _window_fits(d.time.to_numpy(), d.theta.to_numpy(), d.theta_dot.to_numpy(),
                                   d.Cm.to_numpy(), period, scale)}
    spec = prepare_spec(apply_overrides(load_spec(OPENFOAM_SPEC), level=level), "pitch", 0.0)
    st = Study(study / "openfoam")
    job = make_job(spec, st, build_case_mesh(spec, st))
    motion = job.case_dir / "motion"
    if (motion / "postProcessing").exists():
        import pandas as pd

        raw = OpenFOAMAdapter()._history(job, motion, pd.DataFrame(columns=["time", "inner_iters", "res_initial",
                                                                           "res_final"]), "", False)
        t = raw.data.time.to_numpy()
        kin = job.kinematics
        rec["openfoam"] = _window_fits(t, np.asarray(kin.theta(t)) * np.ones_like(t), np.asarray(kin.theta_dot(t)),
                                       raw.data.Cm.to_numpy(), period, scale)
        rec["openfoam_reached_cycles"] = float(t[-1] / period) if len(t) else 0.0
        wall, cpu = logged_times(job.case_dir)
        rec.update(openfoam_logged_wall_s=wall, openfoam_logged_cpu_s=cpu)
    store.put(f"compare/{level}/windows", rec, started)


def write_report(store: Store, out: Path = REPO / "docs" / "performance.md") -> Path:
    lines = ["# Performance of the bundled solver", "",
             "Produced by `make bench` (benchmarks/bench.py); raw numbers with their provenance in",
             "[bench/results.json](bench/results.json). Re-running resumes; a record of other code is",
             "re-measured, `--force` re-measures all. Under each table: the commit, the dates and how busy",
             "the machine was with other work at the start and the end of each measurement (on a shared",
             "machine the wall times are upper bounds). Peak RSS per cell includes the fixed start-up",
             "memory, which dominates on the small meshes.", ""]
    rows = [(k, v) for k, v in sorted(store.data.items()) if k.startswith("throughput/")]
    if rows:
        lines += ["## Residual throughput (second order, Venkatakrishnan limiter, HLLC)", "",
                  "Commands: `fosc-solver --bench N solver.cfg --threads T` in the pitching case of the inner-iteration",
                  "run below (cell residuals on its mesh, flow and settings; records before 2026-12-15 20:00 UTC ran it on",
                  "the bare mesh with the solver's old built-in settings, M 2 and every boundary a far field); inner",
                  f"iterations from a real pitching run of {INNER_STEPS} time steps with {INNER_ITERS} inner iterations each,",
                  "timed by the solver (the time-accurate phase of solver.log: every part of a time step, no steady start).", "",
                  "| mesh | cells | threads | cell residuals / s | inner iterations x cells / s | peak RSS per cell [B] |",
                  "|---|---|---|---|---|---|"]
        for k, v in rows:
            inner = f"{v['inner_iterations_per_second']:.3g}" if "inner_run_seconds" in v else "not measured"
            lines.append(f"| ANF {v['level']} | {int(v['cells'])} | {int(v['threads'])} | {v['cell_residuals_per_second']:.3g} "
                         f"| {inner} | {v['peak_rss_bytes_per_cell']:.0f} |")
        lines += ["", describe_provenance([v for _, v in rows]), ""]
    for solver in ("bundled", "openfoam"):
        for level in ("coarse", "medium"):
            rows = [(k, v) for k, v in store.data.items() if k.startswith(f"tta/{solver}/{level}/") and "error" not in v]
            if not rows:
                continue
            rows.sort(key=lambda kv: (-kv[1]["steps_per_cycle"], -kv[1]["cycles"]))
            ref = rows[0][1]
            lines += [f"## Time to answer: {solver}, ANF {level}, alpha 0, pitching, 2 threads", "",
                      describe_provenance([v for _, v in rows]), "",
                      f"Command: `fosc run --mode pitch --alpha 0 --level {level} --solver {solver} --steps-per-cycle S --cycles C`.",
                      f"Reference: {ref['steps_per_cycle']} steps per cycle x {ref['cycles']} cycles, damping sum {ref['damping_sum']:.2f}.", "",
                      "| steps/cycle | cycles | damping sum | error vs reference | Cm_alpha | wall [s] |", "|---|---|---|---|---|---|"]
            best = None
            for _, v in rows:
                err = (v["damping_sum"] - ref["damping_sum"]) / ref["damping_sum"]
                lines.append(f"| {v['steps_per_cycle']} | {v['cycles']} | {v['damping_sum']:.2f} | {100 * err:+.2f} % "
                             f"| {v['Cm_alpha']:.3f} | {v['wall_s']:.0f}{' (' + v['note'] + ')' if v.get('note') else ''} |")
                if abs(err) <= 0.01 and (best is None or v["wall_s"] < best["wall_s"]):
                    best = v
            if best:
                lines += ["", f"**Time to answer (within 1 % of the reference): {best['wall_s']:.0f} s** "
                          f"({best['steps_per_cycle']} steps per cycle x {best['cycles']} cycles, steady start included)."]
            # hand-timed comparisons with older code (not reproducible by this script) live in their
            # own file, so that re-writing this report keeps them
            if solver == "bundled" and level == "medium" and RETIMED.exists():
                lines += ["", RETIMED.read_text().rstrip()]
            if solver == "bundled" and level == "medium" and ref["steps_per_cycle"] == 200 and ref["cycles"] == 3:
                steps = ref["steps_per_cycle"] * ref["cycles"]
                lines += ["", f"At the reference work's resolution (200 steps per cycle x 3 cycles) the case takes "
                          f"{ref['wall_s']:.0f} s, {ref['wall_s'] / steps:.2f} s per step with the steady start spread over "
                          f"the steps ({int(store.get(f'throughput/{level}/t2', {}).get('cells', 0)) or 'medium'} cells). "
                          "For another solver's cost on this case see docs/reference.md, \"Other solvers\" (a cited "
                          "figure, not measured by this benchmark)."]
            lines.append("")
    bd, of = store.get("compare/coarse/bundled"), store.get("compare/coarse/openfoam")
    if bd:
        lines += ["## OpenFOAM against the bundled solver: same ANF coarse mesh, same case, one run", "",
                  describe_provenance([r for r in (bd, of) if r]), "",
                  "Command: `python benchmarks/bench.py --only openfoam`, which runs `fosc run --case "
                  "cases/anf-openfoam.toml --mode pitch --alpha 0 --level coarse --solver S --threads 2` for "
                  "S = bundled, then openfoam (pitch, alpha 0, 1 deg, k 0.0898, 200 steps x 1 cycle fitted "
                  "whole from the steady state; OpenFOAM: rhoCentralDyMFoam on 2 MPI processes, started from "
                  "the bundled steady state + 2 L/V of rhoCentralFoam; docs/openfoam.md).", "",
                  "| solver | damping sum | Cm_alpha | fit R² | wall [s] |", "|---|---|---|---|---|",
                  f"| bundled | {bd['damping_sum']:.2f} | {bd['Cm_alpha']:.3f} | {bd['r2']:.5f} | {bd['wall_s']:.0f} |"]
        if of:
            # the solver clock times come from the logs; a record without them names that, never prints nan
            cpu = (f"; solver CPU of the master rank {of['logged_cpu_s']:.0f}" if "logged_cpu_s" in of
                   else "; solver CPU not recorded")
            lines += [f"| openfoam | {of['damping_sum']:.2f} | {of['Cm_alpha']:.3f} | {of['r2']:.5f} | "
                      f"{of['wall_s']:.0f}{' (resumed: solver clock times summed)' if of.get('resumed') else ''}{cpu} |",
                      "", f"**Ratios OpenFOAM / bundled: time to answer {of['wall_s'] / bd['wall_s']:.0f}, "
                      f"damping sum {of['damping_sum'] / bd['damping_sum']:.3f}, "
                      f"Cm_alpha {of['Cm_alpha'] / bd['Cm_alpha']:.3f}.**"]
        else:
            lines += ["| openfoam | (not finished: `make bench` resumes it from its checkpoint) | | | |"]
        lines.append("")
    lines += bench_fast.report_lines(store)
    if RANS_MEDIUM.exists():
        lines += [RANS_MEDIUM.read_text().rstrip(), ""]
    win = store.get("compare/coarse/windows")
    if win and win.get("openfoam"):
        lines += ["### Both solvers fitted over the same part of the cycle", "",
                  "Pitching fit over [0, w T] from the start of the oscillation (`bench.py --only windows`: "
                  "the bundled history and OpenFOAM's force output as far as the run has got, "
                  f"{win['openfoam_reached_cycles']:.3f} cycle when recorded; OpenFOAM solver time so far "
                  f"{win['openfoam_logged_wall_s']:.0f} s wall, {win['openfoam_logged_cpu_s']:.0f} s CPU of the "
                  "master rank, steady start included).", "", describe_provenance([win]), "",
                  "| w (cycles) | fit | bundled damping sum | OpenFOAM damping sum | ratio | bundled Cm_alpha | OpenFOAM Cm_alpha | ratio | drift of Cm0 per cycle (bundled / OpenFOAM) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for w, b in win["bundled"].items():
            o = win["openfoam"].get(w)
            if not o:
                continue
            for label, sfx in (("3 terms", ""), ("+ drift", "_drift")):
                drift = f"{b['drift_per_cycle']:+.4f} / {o['drift_per_cycle']:+.4f}" if sfx else ""
                lines.append(f"| {w} | {label} | {b['damping_sum' + sfx]:.2f} | {o['damping_sum' + sfx]:.2f} | "
                             f"{o['damping_sum' + sfx] / b['damping_sum' + sfx]:.3f} | {b['Cm_alpha' + sfx]:.3f} | "
                             f"{o['Cm_alpha' + sfx]:.3f} | {o['Cm_alpha' + sfx] / b['Cm_alpha' + sfx]:.3f} | {drift} |")
        lines.append("")
    write_atomic(out, "\n".join(lines) + "\n")
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=["throughput", "tta", "openfoam", "windows", "fast"], default=None)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--levels", default="coarse,medium")
    ap.add_argument("--report-only", action="store_true",
                    help="write docs/performance.md from the stored records, measure nothing")
    args = ap.parse_args()
    store = Store(STORE, force=args.force)
    if args.report_only:
        say(f"wrote {write_report(store)} (report only, nothing measured)")
        return
    if args.only in (None, "throughput"):
        throughput(store)
        write_report(store)
    if args.only in (None, "tta"):
        for level in args.levels.split(","):
            time_to_answer(store, level)
            write_report(store)
    if args.only in (None, "fast"):
        for level in args.levels.split(","):
            bench_fast.steady_start(store, level)
            bench_fast.lfd_three_modes(store, level)
            bench_fast.time_domain_inner(store, level)
            write_report(store)
    if args.only in (None, "openfoam"):
        compare_openfoam(store)
        window_comparison(store)
        write_report(store)
    if args.only == "windows":  # the same-window fits of both solvers, e.g. while OpenFOAM still runs
        window_comparison(store)
    say(f"wrote {write_report(store)}")


if __name__ == "__main__":
    main()
