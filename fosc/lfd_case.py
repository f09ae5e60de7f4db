"""The oscillating modes at one angle of attack by the linearised frequency domain (docs/lfd.md).

One solver run per angle: the steady state at the mean condition, then one linear solve per mode
about it (same steady state, same preconditioner). Each mode gets a history-like record
`study/results/<mode>_a<alpha>.h5` (method = lfd; fosc.lfd.record) that fit, separate and report
read like a time-domain history. `--method auto` asks the solver to skip the linear solves when
the steady start does not converge; those modes then run in the time domain (fosc.case.run_case)
and their history says why (`method_note`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Sequence

from fosc.adapter import Progress, SolverAdapter
from fosc.case import (CaseOutcome, build_case_mesh, check_solver, completed_history, make_job, prepare_spec,
                       run_case, take_case_lock)
from fosc.errors import FoscError, SolverError
from fosc.layout import Study
from fosc.motion import OSCILLATING_MODES, Kinematics
from fosc.names import case_name
from fosc.provenance import solver_history_attributes, write_case_json
from fosc.spec import CaseSpec, apply_overrides


def lfd_case_name(alpha0_deg: float) -> str:
    """The case directory of the LFD run at one angle (shared by its modes): `lfd_a10`."""
    return f"lfd_a{float(alpha0_deg):g}"


def check_lfd_solver(adapter: SolverAdapter, method: str) -> None:
    """FoscError unless the solver has a linearised frequency domain (before any work)."""
    if not adapter.supports_lfd:
        raise FoscError(f"--method {method}: the solver {adapter.name!r} has no linearised frequency domain",
                        "use --method time_domain, or the bundled solver")


def run_lfd_cases(spec: CaseSpec, modes: Sequence[str], alpha0_deg: float, study_dir: Path | str,
                  solver_name: str | None = None, progress: Progress | None = None, *, force: bool = False,
                  threads: int | None = None, mesh=None, log: Callable[[str], None] | None = None,
                  lock_wait: float | None = None,
                  case_progress: Callable[[str], Progress | None] | None = None) -> list[CaseOutcome]:
    """LFD (spec.motion.method = lfd or auto) of the given oscillating modes at alpha0_deg; one
    CaseOutcome per mode. FoscError before any work on bad input; SolverError if the run fails.

    `progress` follows the LFD run; `case_progress(case)` gives the progress of a mode's own
    time-domain run (auto's fallback; default `progress`). The angle's LFD case directory is
    held under its case lock for the whole group, fallback included: if another process holds
    it, wait at most `lock_wait` s (None: as long as it takes) and return "busy" outcomes then."""
    from fosc import lfd
    from fosc.history import now_iso, seconds_between, write_history

    method = spec.motion.method
    bad = [m for m in modes if m not in OSCILLATING_MODES]
    if bad:
        raise FoscError(f"--method {method}: mode {bad[0]!r} does not oscillate",
                        "the linearised frequency domain needs pitch, plunge or flap")
    study = Study(Path(study_dir))
    specs = {m: prepare_spec(spec, m, alpha0_deg, solver_name) for m in modes}
    alpha = specs[modes[0]].motion.alpha_deg
    outcomes: list[CaseOutcome] = []
    todo = []
    for m in modes:
        path = study.history_path(case_name(m, alpha))
        if not force and completed_history(path, specs[m].flow.model):
            outcomes.append(CaseOutcome(case_name(m, alpha), m, alpha, "skipped", path, "complete history exists"))
        else:
            todo.append(m)
    if not todo:
        return outcomes
    adapter = check_solver(specs[todo[0]])
    check_lfd_solver(adapter, method)
    steady = prepare_spec(spec, "steady", alpha0_deg, solver_name)
    if mesh is None:
        mesh = build_case_mesh(steady, study, progress=log)
    job = make_job(steady, study, mesh, threads)
    job.name = lfd_case_name(alpha)
    job.case_dir = study.case_dir(job.name)
    kins = {m: Kinematics.for_mode(m, job.alpha0, math.radians(specs[m].motion.amplitude_deg), specs[m].omega,
                                   job.flow.velocity) for m in todo}
    job.lfd_require_steady = method == "auto"
    # the LFD run of this angle is one case directory: computed by one process at a time; the lock
    # covers the fallback too, so a process that waited for it finds every mode complete
    lock, held = take_case_lock(job.case_dir, job.name, log, lock_wait)
    if not held:
        return outcomes + [CaseOutcome(case_name(m, alpha), m, alpha, "busy", study.history_path(case_name(m, alpha)),
                                       f"being computed by {lock.holder.describe()}") for m in todo]
    try:
        paths = {m: study.history_path(case_name(m, alpha)) for m in todo}
        done = [m for m in todo if not force and completed_history(paths[m])]  # by the process we waited for
        outcomes += [CaseOutcome(case_name(m, alpha), m, alpha, "skipped", paths[m], "complete history exists")
                     for m in done]
        todo = [m for m in todo if m not in done]
        if not todo:
            return outcomes
        composed = lfd.composition({m: kins[m] for m in todo}) if spec.motion.lfd_compose else {}
        solve = [m for m in todo if m not in composed]
        job.lfd_modes = lfd.lfd_modes_table({m: kins[m] for m in solve})
        if force:
            for stale in adapter.resume_files:
                (job.case_dir / stale).unlink(missing_ok=True)
        job.case_dir.mkdir(parents=True, exist_ok=True)
        started = now_iso()
        write_case_json(job, steady, {"started": started, "status": "running", "method": method, "modes": list(todo)})
        fallback: list[tuple[str, str]] = []  # (mode, why the steady start is no base state)
        try:
            raw = adapter.run(job, progress)
        except KeyboardInterrupt:  # the steady start resumes from its checkpoint next time
            write_case_json(job, steady, {"started": started, "finished": now_iso(), "method": method,
                                          "modes": list(todo), "status": "interrupted"})
            raise
        except SolverError as exc:
            write_case_json(job, steady, {"started": started, "finished": now_iso(), "method": method,
                                          "modes": list(todo), "status": f"failed: {exc.message}"})
            if method != "auto":
                raise
            # auto: a steady start that fails is no base state to linearise about; the time domain
            # (its own start, with the motion's row-0 grid velocities) may still run: say why
            fallback = [(m, f"failed ({exc.message})") for m in todo]
            todo = []
            raw = None
        finished = now_iso()
        if raw is not None and raw.lfd is None:
            raise FoscError(f"case {job.name}: the solver returned no LFD result", f"see {job.case_dir / 'solver.log'}",
                            exit_code=3)
        rows: dict = {}
        if raw is not None:  # (todo is empty after a failed start)
            result = raw.lfd.set_index("mode")
            rows = {m: result.loc[m] for m in solve}
            for m, coeffs in composed.items():
                rows[m] = lfd.composed_result(rows, coeffs, m)
        for m in todo:
            row = rows[m]
            if row["status"] == "skipped":
                fallback.append((m, str(row["steady_status"])))
                continue
            data, extra = lfd.record(row)
            mjob = make_job(specs[m], study, mesh, threads)
            attrs = solver_history_attributes(specs[m], mjob, raw.solver_version, started, finished)
            attrs.update(extra, lfd_case=job.name, method_requested=method,
                         lfd_linearises=lfd.LINEARISED[specs[m].flow.model])
            how = f"linear solve {row['status']} in {int(row['gmres_iters'])} GMRES iterations"
            if m in composed:
                attrs["lfd_composed_from"] = lfd.composition_text(composed[m])
                how = f"composed as {attrs['lfd_composed_from']} (no solve of its own)"
            path = study.history_path(mjob.name)
            write_history(path, data, attrs, complete=True, status="complete")
            outcomes.append(CaseOutcome(mjob.name, m, alpha, "done", path,
                                        f"lfd: {how} (steady start {row['steady_status']})", n_rows=1))
        if raw is not None:
            write_case_json(job, steady, {"started": started, "finished": finished, "status": "complete",
                                          "method": method, "modes": list(todo)})
        # what the LFD attempt cost goes with each mode it sent to the time domain, so that a
        # study's wall time counts the attempt (once per angle: lfd_attempt_case)
        attempt = {"lfd_attempt_case": job.name, "lfd_attempt_seconds": seconds_between(started, finished)}
        for m, steady_status in fallback:
            outcomes.append(_time_domain_instead(specs[m], m, alpha, steady_status, study, force, threads, mesh, log,
                                                 case_progress(case_name(m, alpha)) if case_progress else progress,
                                                 attempt))
    finally:
        lock.release()
    return outcomes


def _time_domain_instead(spec: CaseSpec, mode: str, alpha: float, steady_status: str, study: Study, force: bool,
                         threads: int | None, mesh, log: Callable[[str], None] | None,
                         progress: Progress | None, attempt: dict | None = None) -> CaseOutcome:
    """auto: a mode whose steady start is no base state, in the time domain; its outcome says why,
    and its history carries the LFD attempt's case and run time (`attempt`)."""
    name = case_name(mode, alpha)
    note = f"auto: steady start {steady_status}, so the time domain instead of LFD"
    if log is not None:
        log(f"{name}: {note}")
    td = apply_overrides(spec, method="time_domain")
    try:
        out = run_case(td, mode, alpha, study.root, progress=progress, force=force, threads=threads, mesh=mesh,
                       log=log, method_attrs={"method_note": note, **(attempt or {})})
    except FoscError as exc:  # this mode failed; the angle's other modes (and the LFD records) are kept
        return CaseOutcome(name, mode, alpha, "failed", study.history_path(name), f"{note}; {exc.message}", exc)
    out.message = f"{note}; {out.message}"
    return out
