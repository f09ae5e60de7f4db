"""One case end to end: spec -> mesh -> solver (through its adapter) -> history file.

A case whose complete history exists is skipped (unless force); a failed case keeps everything
it wrote (partial history with complete = False) and re-running the same command resumes it
(each adapter resumes from its checkpoint when its inputs are unchanged).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np
import pandas as pd

from fosc.adapter import CaseJob, Progress, RawHistory, SolverAdapter, adapter_class
from fosc.errors import FoscError, SolverError
from fosc.layout import Study
from fosc.motion import MODES, Kinematics, time_levels
from fosc.names import case_name
from fosc.provenance import solver_history_attributes, write_case_json
from fosc.spec import CaseSpec, apply_overrides

if TYPE_CHECKING:
    from fosc.lock import CaseLock
    from fosc.mesh import MeshResult

#: solver columns a history keeps (beside time, step and the motion signals)
FORCE_COLUMNS = ("Cm", "CN", "CA", "CY", "Cl", "Cn")
#: the viscous (wall-shear) parts of the force and moment coefficients, written by a viscous solver
#: beside the totals (docs/solver.md, "Viscous flow"); the pressure part is the difference
VISCOUS_COLUMNS = tuple(f"{c}_visc" for c in FORCE_COLUMNS)
SOLVER_COLUMNS = FORCE_COLUMNS + VISCOUS_COLUMNS + ("res_initial", "res_final", "inner_iters")
MOTION_COLUMNS = ("theta", "alpha", "theta_dot", "alpha_dot", "q", "h", "h_dot")


@dataclass
class CaseOutcome:
    name: str
    mode: str
    alpha0_deg: float
    status: str  # "done", "skipped", "failed"
    history: Path | None = None
    message: str = ""
    error: FoscError | None = None
    n_rows: int = 0


def default_threads(jobs: int = 1) -> int:
    """OpenMP threads per solver process when `jobs` run at once: the cores shared out."""
    cores = os.cpu_count() or 1
    return max(1, cores // max(1, jobs))


def prepare_spec(spec: CaseSpec, mode: str, alpha0_deg: float, solver_name: str | None = None) -> CaseSpec:
    """The validated spec of one case (mode and alpha applied); FoscError before any work."""
    if mode not in MODES:
        raise FoscError(f"--mode: unknown mode {mode!r} (allowed: {', '.join(MODES)})",
                        "pitch, plunge and flap oscillate; steady is a single steady solve")
    return apply_overrides(spec, mode=mode, alpha=alpha0_deg, solver=solver_name)


def check_solver(spec: CaseSpec) -> SolverAdapter:
    """The spec's solver adapter, checked to be installed."""
    adapter = adapter_class(spec.solver.name)()
    adapter.check_available()
    return adapter


def build_case_mesh(spec: CaseSpec, study: Study, progress: Callable[[str], None] | None = None,
                    force: bool = False) -> MeshResult:
    from fosc.mesh import build_mesh

    bl = None
    if spec.mesh.kind == "rans":
        bl = {**spec.mesh.boundary_layer, "reynolds_per_m": spec.flow_state().reynolds_per_m}
    try:
        return build_mesh(spec.body.kind, spec.body.params, spec.mesh.level, study.root,
                          progress=progress, force=force, boundary_layer=bl)
    except FoscError as exc:  # the mesh helper's own message and hint (MeshInputError)
        raise FoscError(f"mesh: {exc.message}", exc.hint, exc.exit_code) from None
    except ValueError as exc:  # the mesh helper's other input errors
        raise FoscError(f"mesh: {exc}", "check [body.params] and [mesh] of the case spec") from None
    except RuntimeError as exc:
        raise FoscError(f"mesh: {exc}", "see the gmsh messages above; try another [mesh] level",
                        exit_code=3) from None


def make_job(spec: CaseSpec, study: Study, mesh, threads: int | None = None) -> CaseJob:
    """CaseJob of one case (spec already carries mode and alpha)."""
    mode, alpha0 = spec.motion.mode, math.radians(spec.motion.alpha_deg)
    flow = spec.flow_state()
    if mode == "steady":
        kin = Kinematics.for_mode(mode, alpha0, 0.0, 0.0, flow.velocity)
        times, transient_steps = np.zeros(0), 0
    else:
        omega = spec.omega
        kin = Kinematics.for_mode(mode, alpha0, math.radians(spec.motion.amplitude_deg), omega, flow.velocity)
        times = time_levels(omega, spec.motion.cycles, spec.motion.steps_per_cycle)
        # the last quarter cycle before the fitted ones at inner_tol: the state the fit starts from is
        # then converged as tightly as the fitted steps (plate tiny: damping sum unchanged to 1e-5 with
        # the first 12 of 16 transient steps at 0.03 or 0.1, 0.4 % off with all 16 at 1e-2; docs/solver.md)
        spc = spec.motion.steps_per_cycle
        transient_steps = max(spec.motion.transient_cycles * spc - spc // 4, 0)
    name = case_name(mode, spec.motion.alpha_deg)
    return CaseJob(
        name=name, mode=mode, alpha0=alpha0, case_dir=study.case_dir(name), mesh=mesh, flow=flow,
        reference_length=spec.reference.length, reference_area=spec.reference_area(mesh),
        moment_reference=spec.reference.pivot, kinematics=kin, times=times, transient_steps=transient_steps,
        solver_settings=dict(spec.solver.settings), boundary_conditions=spec.boundary_conditions(
            mesh.markers, adapter_class(spec.solver.name).default_boundary_conditions),
        threads=threads or spec.solver.threads or default_threads(1), spec_json=spec.to_json(),
    )


def merge_history(job: CaseJob, raw_data: pd.DataFrame) -> pd.DataFrame:
    """Solver columns + the motion signals of fosc.motion at the history times.
    Steady: time column = iteration number, motion signals constant (those of t = 0)."""
    data = raw_data.copy()
    if "step" in data and data["step"].duplicated().any():
        # a restarted run may repeat the steps after its last checkpoint: the later rows win
        data = data.drop_duplicates("step", keep="last").sort_values("step", kind="stable")
    data = data.reset_index(drop=True)
    if job.unsteady:
        t = data["time"].to_numpy(dtype=float) if "time" in data else np.zeros(len(data))
        sig = job.kinematics.signals(t) if len(t) else {k: np.zeros(0) for k in
                                                        job.kinematics.signals(np.zeros(1))}
        time = t
    else:
        it = data["step"].to_numpy(dtype=float) if "step" in data else np.arange(len(data), dtype=float)
        s0 = job.kinematics.signals(np.zeros(1))
        sig = {k: np.full(len(data), float(np.asarray(v).reshape(-1)[0])) for k, v in s0.items()}
        time = it
    out = pd.DataFrame({"time": np.asarray(time, dtype=float)})
    for key in MOTION_COLUMNS:
        out[key] = np.asarray(sig[key], dtype=float).reshape(-1)
    for col in SOLVER_COLUMNS:
        if col in data:
            out[col] = data[col].to_numpy(dtype=float)
    if "step" in data:
        out["step"] = data["step"].to_numpy(dtype=float)
    return out


def completed_history(path: Path, model: str | None = None) -> bool:
    """True if a complete history is at `path`. With `model` (the case's flow model): a complete
    history of another model is an input error, so that an Euler result never stands for a
    laminar or SA case (histories written before the flow model existed are Euler)."""
    if not path.exists():
        return False
    try:
        from fosc.history import read_history

        hist = read_history(path)
    except Exception:  # noqa: BLE001 - unreadable: treat as not done (it will be rewritten)
        return False
    if not hist.complete:
        return False
    found = str(hist.attrs.get("flow_model", "euler"))
    if model is not None and found != model:
        raise FoscError(f"{path} holds a complete {found} result; this case asks for the {model} model",
                        "use another --study for the other flow model, or --force to replace the result")
    return True


def _has_rows(data: pd.DataFrame | None) -> bool:
    return data is not None and len(data) > 0 and "Cm" in data


def run_case(spec: CaseSpec, mode: str, alpha0_deg: float, study_dir: Path | str,
             solver_name: str | None = None, progress: Progress | None = None, *, force: bool = False,
             threads: int | None = None, mesh=None, log: Callable[[str], None] | None = None,
             lock_wait: float | None = None, method_attrs: Mapping[str, object] | None = None) -> CaseOutcome:
    """One case end to end. Raises FoscError on bad input (nothing written) and SolverError on a
    failed run (partial history written with complete = False, case directory kept).
    This is the time domain; spec.motion.method lfd / auto: fosc.lfd_case.run_lfd_cases.

    The case is computed under its case lock (fosc.lock): if another process holds it, wait at
    most `lock_wait` s (None: as long as it takes; log says so) and return status "busy" then."""
    spec = prepare_spec(spec, mode, alpha0_deg, solver_name)
    study = Study(Path(study_dir))
    name = case_name(mode, spec.motion.alpha_deg)
    hist_path = study.history_path(name)
    if not force and completed_history(hist_path, spec.flow.model):
        return CaseOutcome(name, mode, spec.motion.alpha_deg, "skipped", hist_path, "complete history exists")
    adapter = check_solver(spec)
    if mesh is None:
        mesh = build_case_mesh(spec, study, progress=log)
    lock, held = take_case_lock(study.case_dir(name), name, log, lock_wait)
    if not held:
        return CaseOutcome(name, mode, spec.motion.alpha_deg, "busy", hist_path,
                           f"being computed by {lock.holder.describe()}")
    try:
        if not force and completed_history(hist_path, spec.flow.model):  # finished by the process we waited for
            return CaseOutcome(name, mode, spec.motion.alpha_deg, "skipped", hist_path, "complete history exists")
        return _run_locked(spec, study, name, hist_path, adapter, mesh, lock, progress, force, threads,
                           log, method_attrs)
    finally:
        lock.release()


def take_case_lock(case_dir: Path, name: str, log: Callable[[str], None] | None = None,
                   wait: float | None = None) -> tuple[CaseLock, bool]:
    """The case lock of a case directory (fosc.lock), and whether it was taken: if another
    process holds it, wait at most `wait` s (None: as long as it takes; log says so once).
    The caller releases it, and re-checks what the process it waited for may have finished."""
    from fosc.lock import CaseLock, owner_name

    lock = CaseLock(case_dir, owner=owner_name())
    waiting = (lambda holder: log(f"{name}: being computed by {holder.describe()}; waiting"
                                  + (f" up to {wait:g} s" if wait else ""))) if log else None
    return lock, lock.acquire(wait=wait, on_wait=waiting)


def _run_locked(spec: CaseSpec, study: Study, name: str, hist_path: Path, adapter: SolverAdapter, mesh, lock,
                progress: Progress | None, force: bool, threads: int | None,
                log: Callable[[str], None] | None = None,
                method_attrs: Mapping[str, object] | None = None) -> CaseOutcome:
    from fosc.history import now_iso, write_history

    mode = spec.motion.mode
    job = make_job(spec, study, mesh, threads)
    if force:  # a fresh run: the old checkpoint must not be resumed
        for stale in adapter.resume_files:
            (job.case_dir / stale).unlink(missing_ok=True)
    job.case_dir.mkdir(parents=True, exist_ok=True)
    started = now_iso()
    write_case_json(job, spec, {"started": started, "status": "running"})

    def keep(data: pd.DataFrame, solver_version: str, finished: str, complete: bool, status: str,
             solver_attrs: dict | None = None) -> pd.DataFrame:
        lock.check()  # only the owner of the case writes its history
        merged = merge_history(job, data)
        attrs = {**solver_history_attributes(spec, job, solver_version, started, finished), **(solver_attrs or {})}
        attrs["method"] = "time_domain"
        attrs.update(method_attrs or {})  # why the time domain (auto's fallback: method_note, the LFD attempt)
        write_history(hist_path, merged, attrs, complete=complete, status=status)
        return merged

    try:
        raw, cycling = run_cycles(spec, job, adapter, progress, fresh=force)
    except SolverError as exc:
        finished = now_iso()
        raw, reason = exc.history, exc.message
        if raw is not None and _has_rows(raw.data):
            keep(raw.data, raw.solver_version, finished, False, f"incomplete: {reason}", raw.attrs)
        write_case_json(job, spec, {"started": started, "finished": finished,
                                    "status": f"incomplete: {reason}", "history": str(hist_path)})
        raise
    except KeyboardInterrupt:
        _keep_after_interrupt(job, spec, adapter, started, keep)
        raise
    finished = now_iso()
    if not _has_rows(raw.data):
        write_case_json(job, spec, {"started": started, "finished": finished,
                                    "status": "incomplete: the solver wrote no history"})
        raise SolverError(f"case {name}: the solver {spec.solver.name} finished but wrote no history "
                          f"(no rows with Cm)", f"see {job.case_dir / 'solver.log'}")
    status = "complete" if raw.complete else f"incomplete: {raw.message or 'solver reported incomplete'}"
    data = keep(raw.data, raw.solver_version, finished, bool(raw.complete), status, {**raw.attrs, **cycling})
    write_case_json(job, spec, {"started": started, "finished": finished, "status": status,
                                "history": str(hist_path), "rows": len(data), **raw.attrs, **cycling})
    if raw.attrs.get("steady_status") == "unsteady" and log is not None:
        how = {"stalled": "its residual stalled (steady_giveup_window)",
               "newton_failed": "its Newton steps kept failing (steady_newton_max_failures)"}.get(
                   str(raw.attrs.get("steady_ended")), "steady_max_iter")
        log(f"case {name}: the steady start neither converged nor settled in "
            f"{raw.attrs.get('steady_iterations')} iterations, stopped by {how} (steady_status = unsteady in the history)")
    if not raw.complete:
        raise SolverError(f"case {name}: {status}", f"see {job.case_dir / 'solver.log'}")
    return CaseOutcome(name, mode, spec.motion.alpha_deg, "done", hist_path, status, n_rows=len(data))


def run_cycles(spec: CaseSpec, job: CaseJob, adapter: SolverAdapter,
               progress: Progress | None = None, fresh: bool = False) -> tuple[RawHistory, dict[str, object]]:
    """The time-domain run, cycle by cycle when it may stop early ([motion] periodic_tol): after
    transient_cycles + 2 cycles, and after each further one, the damping term of the mode is fitted
    cycle by cycle; the run stops once it changed by less than periodic_tol between the last two
    cycles, else at `cycles`. Each further cycle resumes the solver from its checkpoint (same
    history to the last bit as one run). Returns the raw history and the record of how it stopped:
    cycles_run, cycle_stop (early | cycle_cap), damping_change, damping_spread (the uncertainty:
    |difference| of the last two cycles' damping terms). job.times ends up as far as it ran.
    fresh: the checkpoint was removed (--force), so the rows of an earlier run say nothing."""
    m = spec.motion
    first = m.transient_cycles + 2  # the first cycle count a change can be judged at
    if not job.unsteady:
        return adapter.run(job, progress), {}
    if m.periodic_tol <= 0 or m.cycles <= first or not adapter.extends_runs:
        raw = adapter.run(job, progress)
        return raw, _cycle_record(spec, job, raw.data, m.cycles)
    times, per = job.times, m.steps_per_cycle
    # resume where an interrupted run got to: a checkpoint is never past the rows of its history
    done = None if fresh else adapter.partial_history(job)
    steps = int(done["step"].max()) if done is not None and len(done) and "step" in done else 0
    cycles = min(m.cycles, max(first, -(-steps // per)))
    while True:
        job.times = times[: cycles * per + 1]
        raw = adapter.run(job, progress)
        record = _cycle_record(spec, job, raw.data, cycles)
        if cycles >= m.cycles or record.get("damping_change", math.inf) < m.periodic_tol:
            if cycles < m.cycles:
                record["cycle_stop"] = "early"
            return raw, record
        cycles += 1


def _cycle_record(spec: CaseSpec, job: CaseJob, data: pd.DataFrame, cycles: int) -> dict[str, object]:
    """How many cycles ran and what the cycle-by-cycle fit of the damping term says about them."""
    from fosc.fit import fit_case
    from fosc.history import History

    record: dict[str, object] = {"cycles_run": cycles, "cycle_stop": "cycle_cap",
                                 "periodic_tol": spec.motion.periodic_tol}
    try:
        attrs = solver_history_attributes(spec, job, "", "", "")
        fit = fit_case(History(merge_history(job, data), attrs, complete=True))
    except FoscError:  # too few rows for a fit: nothing to say about the cycles
        return record
    if math.isfinite(fit.damping_change):
        record.update(damping_change=fit.damping_change, damping_spread=fit.damping_spread)
    return record


def _keep_after_interrupt(job: CaseJob, spec: CaseSpec, adapter: SolverAdapter, started: str, keep) -> None:
    """After Ctrl-C: whatever the solver flushed so far, as an incomplete history."""
    from fosc.history import now_iso

    reason = "interrupted"
    try:
        data = adapter.partial_history(job)
        if _has_rows(data):
            keep(data, "", now_iso(), False, f"incomplete: {reason}")
        write_case_json(job, spec, {"started": started, "status": f"incomplete: {reason}"})
    except Exception:  # noqa: BLE001 - never mask the interrupt itself
        pass
