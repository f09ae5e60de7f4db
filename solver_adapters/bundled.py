"""The bundled C++ finite-volume solver (solver/ in the repository, fosc/_bin/fosc-solver installed)."""
from __future__ import annotations

import json
import os
import subprocess
import sysconfig
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from fosc.adapter import CaseJob, Progress, RawHistory
from fosc.errors import FoscError, SolverError
from fosc.io import replace_atomically

from .base import TemplatedAdapter, render_template, stream_subprocess

if TYPE_CHECKING:  # numpy and pandas load with the first run: checking a spec needs neither
    import numpy as np
    import pandas as pd

# A wheel puts the binary beside this package (fosc/_bin); an editable install puts it in
# site-packages while the Python sources stay in the checkout, which may also hold a dev build.
_HERE = Path(__file__).resolve().parent.parent
_CANDIDATES = (
    _HERE / "_bin" / "fosc-solver",
    Path(sysconfig.get_paths()["platlib"]) / "fosc" / "_bin" / "fosc-solver",
    _HERE / "build" / "dev" / "solver" / "fosc-solver",
)


class BundledSettings(BaseModel):
    """[solver.settings] of a case spec when solver = "bundled": every tunable key of solver.cfg.

    The one source of these keys and their defaults: templates/bundled/solver.cfg.j2 renders
    every field (fosc-solver rejects a config that lacks one and has no defaults of its own);
    each field's description is the key's documentation (docs/solver.md "Config keys" is
    generated from it by `config_keys_markdown()`). The other keys of solver.cfg are facts of
    the case (mesh, flow, reference values, motion) and come from the CaseJob."""

    model_config = ConfigDict(extra="forbid")

    # discretisation
    order: Literal[1, 2] = Field(2, description="spatial order (2: limited linear reconstruction)")
    limiter: Literal["venkatakrishnan", "venkatakrishnan_differentiable", "none"] = Field(
        "venkatakrishnan", description="slope limiter of the second-order reconstruction; "
        "venkatakrishnan_differentiable: its stencil max/min, sign switch and min over faces smoothed "
        "(solver/src/limiter.hpp), so finite-difference linearisations (LFD) see the operator a small "
        "oscillation sees")
    venkat_k: float = Field(5.0, gt=0, description="Venkatakrishnan K: eps^2 = (K h / ref_length)^3 ref^2")
    flux: Literal["hllc", "roe"] = Field("hllc", description="Riemann solver: HLLC or Roe with Harten entropy fix")
    gradient: Literal["least_squares", "green_gauss"] = Field(
        "least_squares", description="gradient of the primitive variables")
    ls_stencil: Literal["vertex", "face2"] = Field(
        "vertex", description="least-squares stencil: cells sharing a node, or face neighbours and theirs")
    # steady (pseudo-time) phase, also the start of every unsteady run
    steady_max_iter: int = Field(800, ge=1, description="steady iterations at most")
    steady_tol: float = Field(1e-6, gt=0, lt=1, description="steady: stop at this drop of the residual from the first")
    cfl_min: float = Field(5.0, gt=0, description="steady: CFL of the first iteration")
    cfl_max: float = Field(100.0, gt=0, description="steady: CFL at the end of the ramp")
    cfl_ramp_iters: int = Field(100, ge=0, description="steady: iterations of the geometric ramp cfl_min -> cfl_max")
    cfl_floor: float = Field(0.5, gt=0, description="steady: lower bound of the local CFL, which halves where an update is damped")
    cfl_growth: float = Field(1.1, ge=1, description="steady: regrowth factor of the local CFL per iteration")
    first_order_iters: int = Field(
        150, ge=0, description="steady: order 1 for at most this many iterations (0 = no first-order start)")
    first_order_drop: float = Field(
        1e-2, gt=0, le=1, description="steady: ... or until the residual has dropped by this factor")
    limiter_freeze: float = Field(
        1e-2, ge=0, lt=1, description="steady: freeze the limiter once the residual has dropped by this factor (0 = never; "
        "an LU-SGS start also freezes it where the residual stalls first, see steady_stall_window)")
    limiter_freeze_iter: int = Field(0, ge=0, description="steady: freeze the limiter at this iteration (0 = never)")
    steady_solver: Literal["auto", "lusgs", "newton"] = Field(
        "auto", description="steady: LU-SGS throughout, or LU-SGS start then (limiter frozen) Newton-GMRES once the "
        "second-order residual has dropped by newton_switch_drop or stalled (linear_solver = gmres: Newton throughout); "
        "auto = newton for the LFD's steady state (it needs a converged one: ANF medium alpha 0 converges in 232 "
        "iterations where LU-SGS is unsteady after 800, docs/solver.md), lusgs otherwise")
    newton_switch_drop: float = Field(
        1e-2, ge=0, lt=1, description="steady newton: switch once the residual has dropped by this factor (0 = on a stall only)")
    steady_stall_window: int = Field(
        50, ge=2, description="steady: the second-order residual has stalled when it fell by less than steady_stall_drop "
        "over this many iterations; then newton switches (... or once stalled), and an LU-SGS start freezes the limiter "
        "(the stall is its chatter: ANF medium alpha 0 then settles in 298 iterations instead of running to 800, docs/solver.md)")
    steady_stall_drop: float = Field(0.1, ge=0, lt=1, description="steady: see steady_stall_window (0 = no stall test)")
    steady_giveup_window: int = Field(
        250, ge=0, description="steady: stop as unsteady once the second-order residual has made no new low (by "
        "steady_stall_drop) for this many iterations (0 = run to steady_max_iter; must be > steady_stall_window). "
        "ANF coarse alpha 35 and 75: no new low after iteration 235 of 800; ANF tiny first order: 194 iterations "
        "without one before it settled, docs/solver.md \"Give up on a stalled start\"")
    steady_newton_max_failures: int = Field(
        10, ge=0, description="steady newton: stop as unsteady once this many Newton steps' linear solves have failed "
        "(each replaced by an LU-SGS update; 0 = never). ANF medium LFD starts: at most 4 failed in those that converged "
        "or settled, 14-133 in those that ended unsteady or diverged, docs/solver.md \"Give up on failing Newton steps\"")
    steady_newton_restarts: int = Field(
        2, ge=0, description="steady newton: restart the Newton stage's pseudo-time (SER from the current residual, local "
        "CFL from cfl_min) when its residual made no new low for steady_stall_window iterations, at most this many times; "
        "the settled test waits until the local CFL is back at cfl_max (0 = never; ANF medium alpha 20, docs/solver.md "
        "\"Restart a stalled Newton stage\")")
    newton_cfl_start: float = Field(
        100.0, gt=0, description="steady newton: pseudo-time CFL at the switch, growing as res_switch / res (SER) ...")
    newton_cfl_max: float = Field(
        1000.0, gt=0, description="steady newton: ... to this (ANF coarse: 19 Newton steps to the 1e-6 residual at 1e3, "
        "45 at 1e4; gmres_cfl_max is the dual-time Newton's)")
    steady_force_tol: float = Field(
        1e-5, ge=0, description="steady: stop once CN and Cm have settled: spread over the window <= tol x max(|CA|, |CN|, |Cm|) "
        "(0 = residual criterion only)")
    start_force_tol: float = Field(
        1e-3, ge=0, description="time domain: steady_force_tol of the steady start of a time-accurate case whose fit "
        "drops a transient cycle (inner_transient_steps > 0), which absorbs the rest (0 = steady_force_tol; ANF coarse 16 x 2: 213 instead of 407 "
        "iterations, derivatives within 0.002 %, docs/solver.md \"The transient cycle costs less\")")
    steady_force_window: int = Field(20, ge=1, description="steady: iterations of the force-settling window")
    # dual time (unsteady runs)
    inner_max_iter: int = Field(50, ge=1, description="dual time: inner iterations per physical step at most")
    inner_tol: float = Field(
        1e-3, gt=0, lt=1, description="dual time: the step's inner iterations stop once its residual has dropped to "
        "this fraction of its residual at U^n (= the first one when starting from U^n; from the extrapolated start, "
        "whose first residual is smaller, the same target is reached sooner)")
    inner_tol_transient: float = Field(
        0.03, ge=0, lt=1, description="dual time: inner_tol in the transient cycles, which the fit drops, but their last "
        "quarter cycle (0 = inner_tol everywhere; ANF coarse 16 x 2: 27 % fewer inner iterations, Cm_alpha and damping "
        "sum within 0.03 %, docs/solver.md \"The transient cycle costs less\")")
    inner_force_tol: float = Field(
        1e-5, ge=0, lt=1, description="dual time: a step's inner iterations also end once CN and Cm have settled, spread "
        "over the last inner_force_window iterations (limiter frozen) <= tol x max(|CA|, |CN|, |Cm|), whichever of this "
        "and inner_tol comes first (0 = inner_tol only; ANF medium alpha 30 pitching 50 x 3: 62 % fewer inner "
        "iterations, steps at the cap 103 -> 2, derivatives within 0.04 %; docs/solver.md \"Inner iterations stop on "
        "the forces\")")
    inner_force_window: int = Field(3, ge=1, description="dual time: inner iterations of the force-settling window")
    cfl_inner: float = Field(100.0, gt=0, description="dual time: pseudo-time CFL of the inner iterations")
    inner_max_change: float = Field(
        0.5, ge=0, description="dual time: each inner update cut per cell to this relative change of density and "
        "pressure (0 = off). Acts only where an update would more than halve them: ANF medium pitch 75, where the "
        "cross flow expands round a square fin edge to near vacuum, diverged at step 27 without it and runs "
        "through with it; ANF coarse pitch alpha 0: never acts (identical history); ANF medium pitch alpha 0: "
        "4 % more inner iterations, Cm_alpha -0.09 %, docs/solver.md \"Cap the inner updates\"")
    limiter_freeze_inner: int = Field(
        5, ge=-1, description="dual time: limiter recomputed in the first k inner iterations of a step, then frozen (0 = never frozen; -1 = the steady phase's limiter for the whole run, the operator LFD linearises)")
    extrapolate: Literal[0, 1] = Field(
        1, description="dual time: 1 = start each step from 2 U^n - U^(n-1) (from U^n after the transient's loose "
        "steps, inner_tol_transient), 0 = from U^n. The limiter is frozen after limiter_freeze_inner iterations, "
        "at a state that depends on the start: from U^n the converged step keeps that "
        "error (thin plate 16 x 2: damping sum 0.34 % off the never-frozen solution, 0.18 % from the extrapolated "
        "start; ANF coarse 50 x 3: 19 % fewer inner iterations), docs/solver.md \"Start each step from the "
        "extrapolated state\"")
    # implicit update
    entropy_floor: float = Field(
        0.5, ge=0, lt=1, description="update: p >= entropy_floor p_inf (rho / rho_inf)^gamma (0 = off)")
    lusgs_omega: float = Field(
        1.0, gt=0, le=2, description="LU-SGS diagonal over-relaxation, D = omega/2 sum lambda A + V/dtau; "
        "well below 1 the implicit update is unstable")
    lusgs_sweeps: int = Field(4, ge=1, description="symmetric Gauss-Seidel sweeps per pseudo-time iteration")
    linear_solver: Literal["auto", "lusgs", "gmres"] = Field(
        "auto", description="implicit update: LU-SGS iterations, or Newton-GMRES (finite-difference J v of the full residual); "
        "auto = gmres for the viscous models (laminar, sa: LU-SGS is 50-100 times slower there, docs/rans.md), "
        "lusgs for euler")
    gmres_preconditioner: Literal["ilu", "lusgs"] = Field(
        "ilu", description="GMRES preconditioner: block ILU(0) of diag(V/dtau + a0 V/dt) + first-order Roe-type Jacobian, "
        "or LU-SGS sweeps")
    ilu_precision: Literal["single", "double"] = Field("single", description="GMRES: storage of the ILU(0) factors")
    jacobian_lag: int = Field(
        1, ge=1, description="GMRES: first-order Jacobian re-assembled every this many Newton steps (always at a new step)")
    newton_max_change: float = Field(
        0.2, ge=0, description="GMRES: Newton step cut per cell to this relative change of density and pressure (0 = off)")
    gmres_restart: int = Field(20, ge=1, le=200, description="GMRES: Krylov vectors per cycle")
    gmres_max_iter: int = Field(0, ge=0, description="GMRES: iterations per Newton step at most (0 = gmres_restart)")
    gmres_tol: float = Field(0.05, gt=0, lt=1, description="GMRES: relative tolerance of each linear (Newton) solve")
    gmres_cfl_max: float = Field(1e4, gt=0, description="GMRES: upper bound of the SER pseudo-time CFL")
    gmres_jv_order: Literal[1, 2] = Field(2, description="GMRES: order of the residual in the finite-difference J v")
    gmres_precond_sweeps: int = Field(4, ge=1, description="GMRES: symmetric LU-SGS sweeps of the preconditioner")
    # output
    checkpoint_every: int = Field(50, ge=1, description="steps (steady: iterations) between checkpoints; always at the end")
    checkpoint_seconds: float = Field(
        120.0, ge=0, description="also a checkpoint after the step (iteration) that ends this much wall time after the "
        "last one, so an interrupted long run loses at most about that much (0 = steps only; a RANS medium step "
        "takes minutes)")
    # linearised frequency domain (docs/lfd.md; --method lfd / auto)
    lfd_restart: int = Field(60, ge=1, le=500, description="LFD: GMRES Krylov vectors per cycle")
    lfd_max_iter: int = Field(600, ge=1, description="LFD: GMRES iterations per mode at most")
    lfd_augment: int = Field(5, ge=0, description="LFD, with lfd_deflate = 0: of the lfd_restart directions of a GMRES "
                             "cycle, this many are the corrections of the cycles before (LGMRES; ANF coarse: 358 "
                             "iterations to lfd_tol instead of ~850 with 0, docs/lfd.md; must be < lfd_restart)")
    lfd_deflate: int = Field(20, ge=0, description="LFD: GMRES-DR, the harmonic Ritz vectors kept at each restart "
                             "of the lfd_restart-vector cycles (0 = LGMRES with lfd_augment instead). ANF medium alpha "
                             "10: both solves at lfd_tol in 373 / 387 iterations where LGMRES stopped at the 600 cap "
                             "(7e-4, 4e-3); alpha 0: 185 / 190 against 201 / 187; docs/lfd.md; at most lfd_restart - 2")
    lfd_tol: float = Field(
        1e-4, gt=0, lt=1, description="LFD: relative GMRES residual of each mode's linear solve (ANF coarse alpha 0-20, "
        "medium alpha 0: moment amplitudes within 1.2e-4 of those at 1e-5 in 26-37 % fewer iterations, docs/lfd.md; "
        "1e-5 where a small component such as Cm_alphadot at alpha 0 is wanted to better than 5 %)")
    lfd_cfl: float = Field(1e6, gt=0, description="LFD: pseudo-time CFL in the LU-SGS preconditioner's diagonal")
    lfd_precond_sweeps: int = Field(4, ge=1, description="LFD: symmetric LU-SGS sweeps of the preconditioner")
    lfd_limiter: Literal["frozen", "linearised"] = Field(
        "linearised", description="LFD: limiter recomputed in every residual evaluation (the finite differences "
        "linearise it too; closer to the time domain on the ANF, docs/lfd.md), or frozen at the steady state's values")
    lfd_preconditioner: Literal["lusgs", "ilu"] = Field(
        "lusgs", description="LFD: preconditioner of GMRES, LU-SGS sweeps, or the block ILU(0) of the assembled "
        "first-order Jacobian (shift V/dtau at lfd_cfl; fewer iterations on the ANF tiny mesh, many more on the "
        "coarse one, docs/lfd.md)")

    @model_validator(mode="after")
    def _cfl_range(self) -> "BundledSettings":
        if self.cfl_max < self.cfl_min:
            raise ValueError(f"cfl_max ({self.cfl_max}) must be >= cfl_min ({self.cfl_min})")
        if self.steady_giveup_window and self.steady_giveup_window <= self.steady_stall_window:
            raise ValueError(f"steady_giveup_window ({self.steady_giveup_window}) must be 0 (off) or > "
                             f"steady_stall_window ({self.steady_stall_window})")
        if self.newton_cfl_max < self.newton_cfl_start:
            raise ValueError(f"newton_cfl_max ({self.newton_cfl_max}) must be >= newton_cfl_start ({self.newton_cfl_start})")
        if self.lfd_deflate > self.lfd_restart - 2:
            raise ValueError(f"lfd_deflate ({self.lfd_deflate}) must be at most lfd_restart - 2 ({self.lfd_restart - 2}), "
                             "or 0 for LGMRES")
        return self

    def for_case(self, model: str, lfd: bool = False) -> "BundledSettings":
        """These settings for a case of flow model `model` (lfd: the steady state of a linearised
        frequency-domain run): the `auto` values resolved (the one place of those rules; an
        explicit value is kept). The time-domain start stays LU-SGS: its transient cycle absorbs
        an unsettled start, and the Newton start is slower where LU-SGS settles (ANF coarse)."""
        update = {}
        if self.linear_solver == "auto":
            update["linear_solver"] = "lusgs" if model == "euler" else "gmres"
        if self.steady_solver == "auto":
            update["steady_solver"] = "newton" if lfd else "lusgs"
        return self.model_copy(update=update) if update else self

    def config_items(self) -> list[tuple[str, str]]:
        """(key, value) of every field as solver.cfg spells it, in field order."""
        return [(name, str(getattr(self, name))) for name in type(self).model_fields]


def config_keys_markdown() -> str:
    """The table of docs/solver.md "Config keys" (tunable keys): key, default, meaning."""
    rows = ["| key | default | meaning |", "|---|---|---|"]
    for name, field in BundledSettings.model_fields.items():
        rows.append(f"| `{name}` | `{field.default}` | {field.description} |")
    return "\n".join(rows) + "\n"


def solver_binary() -> Path:
    """$FOSC_SOLVER_BIN, else the binary installed in the package, else a development build."""
    env = os.environ.get("FOSC_SOLVER_BIN")
    candidates = [Path(env)] if env else list(_CANDIDATES)
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise FoscError(
        "the bundled solver binary fosc-solver was not found (looked in: "
        + ", ".join(map(str, candidates)) + ")",
        "install fosc with `make setup` (or `pip install .`), which builds it with CMake",
    )


class BundledAdapter(TemplatedAdapter):
    name: ClassVar[str] = "bundled"
    description: ClassVar[str] = "bundled implicit finite-volume Euler / Navier-Stokes / SA solver (C++/OpenMP)"
    settings_model: ClassVar[type[BaseModel]] = BundledSettings
    resume_files: ClassVar[tuple[str, ...]] = ("checkpoint.bin",)
    supports_lfd: ClassVar[bool] = True
    extends_runs: ClassVar[bool] = True
    #: the exit plane (marker `outflow`) as the characteristic far field. Where the flow leaves
    #: supersonically, as everywhere on the ANF's exit plane at alpha 0, that is the interior state,
    #: the same as the `outflow` kind (ANF coarse pitch alpha 0: identical histories). Where a wake
    #: or vortex crosses the plane below the speed of sound, the `outflow` kind's copy of the
    #: interior state sets no pressure and lets fluid back in: ANF medium flap at alpha 45 diverged
    #: at time step 109 with it, the vortex cores at the corner of the exit plane and the lateral far
    #: field falling to 1e-3 of the free-stream density (docs/solver.md "The exit plane"). OpenFOAM's
    #: `farfield` is a fixed free stream, so its adapter keeps the name-based `outflow`.
    default_boundary_conditions: ClassVar[dict[str, str]] = {"outflow": "farfield"}

    def available(self) -> tuple[bool, str]:
        try:
            exe = solver_binary()
        except FoscError as exc:
            return False, exc.message
        out = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=30)
        return out.returncode == 0, (out.stdout.strip() or out.stderr.strip())

    def prepare(self, job: CaseJob) -> Path:
        case_dir = job.case_dir
        case_dir.mkdir(parents=True, exist_ok=True)
        settings = BundledSettings(**job.solver_settings).for_case(job.flow.model, lfd=job.lfd_modes is not None)
        if job.unsteady:
            table = job.kinematics.table(job.times)
            replace_atomically(case_dir / "motion.csv",
                               lambda tmp: table.to_csv(tmp, index=False, float_format="%.17g"))
        if job.lfd_modes is not None:
            replace_atomically(case_dir / "lfd_modes.csv",
                               lambda tmp: job.lfd_modes.to_csv(tmp, index=False, float_format="%.17g"))
        context = dict(
            job=job, settings=settings, mesh_path=str(Path(job.mesh.su2).resolve()),
            bcs=job.boundary_conditions, u_inf=job.free_stream_velocity,
            restart=0, n_steps=job.n_steps,
        )
        cfg = case_dir / "solver.cfg"
        previous = cfg.read_text() if cfg.exists() else None
        render_template(self.template_dir, "solver.cfg.j2", cfg, context)
        # Resume only a run whose inputs are unchanged: the checkpoint belongs to that config
        # (or to a shorter run of it: the time domain runs cycle by cycle, fosc.case).
        if previous is not None and (case_dir / "checkpoint.bin").exists() and \
                _resumable(previous, cfg.read_text()):
            render_template(self.template_dir, "solver.cfg.j2", cfg, {**context, "restart": 1})
        else:  # a fresh run: a steady.json of an earlier run must not describe this one
            (case_dir / "steady.json").unlink(missing_ok=True)
        return case_dir

    def partial_history(self, job: CaseJob) -> pd.DataFrame:
        return read_history_csv(job.case_dir)

    def launch(self, job: CaseJob, progress: Progress | None = None) -> RawHistory:
        exe = solver_binary()
        version = self.available()[1]
        last_error: list[str] = []

        def on_line(line: str) -> None:
            # STEADY lines: the steady start of an unsteady run; PROGRESS: its physical steps
            # (or the steady iterations of a steady/LFD run)
            if line.startswith(("PROGRESS", "STEADY")) and progress is not None:
                parts = line.split()
                try:
                    progress(int(parts[1]), int(parts[2]), float(parts[3]))
                except (IndexError, ValueError):
                    pass
            elif "error" in line.lower() or "diverged" in line.lower():
                last_error.append(line)

        rc = stream_subprocess([exe, "solver.cfg"], job.case_dir, job.case_dir / "solver.log", on_line,
                               env={"OMP_NUM_THREADS": str(job.threads)})
        data = read_history_csv(job.case_dir)
        attrs = steady_status_attrs(job.case_dir)
        if rc == 0:
            lfd_result = None
            if job.lfd_modes is not None:
                from fosc.lfd import read_result

                lfd_result = read_result(job.case_dir / "lfd_result.csv")
            return RawHistory(data, version, complete=True, lfd=lfd_result, attrs=attrs)
        message = last_error[-1] if last_error else f"fosc-solver exited with code {rc}"
        hint = {
            2: "the solver rejected its input: check the case spec (see solver.log in the case directory)",
            3: "the solution diverged: lower cfl_max / cfl_inner or use order = 1 for the start-up; "
               "the history so far was kept",
        }.get(rc, f"see {job.case_dir / 'solver.log'}")
        raw = RawHistory(data, version, complete=False, message=message, attrs=attrs)
        raise SolverError(f"case {job.name}: {message}", hint, exit_code=3 if rc != 2 else 2).with_history(raw)


def steady_status_attrs(case_dir: Path) -> dict[str, object]:
    """How the steady start ended (steady.json of fosc-solver), as history attributes:
    steady_status = converged (residual criterion: the mean flow's and, model = sa, the nu_tilde
    equation's residual both down by steady_tol) | settled (forces and moments) | unsteady
    (neither: the start is not a steady state), steady_ended (which test stopped it: residual | forces |
    stalled, the give-up test of steady_giveup_window | newton_failed, steady_newton_max_failures |
    max_iter), steady_iterations,
    steady_residual_drop, steady_sa_residual_drop (model = sa), steady_force_spread. Empty if the solver wrote none (no steady phase)."""
    path = case_dir / "steady.json"
    if not path.exists():
        return {}
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    out: dict[str, object] = {"steady_status": str(info.get("status", ""))}
    for key in ("ended", "iterations", "residual_drop", "sa_residual_drop", "force_spread"):
        value = info.get(key)
        if value is not None:
            out[f"steady_{key}"] = value
    return out


def _resumable(previous: str, current: str) -> bool:
    """The checkpoint of the `previous` config continues the `current` one: same lines but
    `restart`, `threads` and `n_steps`, and no fewer steps (a checkpoint is never past the
    n_steps it was written for)."""
    def steps(text: str) -> int:
        lines = [ln for ln in text.splitlines() if ln.strip().startswith("n_steps")]
        return int(lines[0].split("=")[1]) if lines else 0

    def rest(text: str) -> str:
        return "\n".join(ln for ln in _without_restart(text).splitlines() if not ln.strip().startswith("n_steps"))

    return rest(previous) == rest(current) and steps(current) >= steps(previous)


def _without_restart(text: str) -> str:
    """The config lines a checkpoint belongs to: all but `restart`, `threads` (the results do
    not depend on the thread count, to round-off: tests/test_solver.py), so a case resumes on a
    worker with another number of cores (a retried Dask or Slurm case), and when checkpoints are
    written (`checkpoint_every`, `checkpoint_seconds`: a restart from any checkpoint is bit-for-bit),
    so a run started before `checkpoint_seconds` existed resumes too."""
    return "\n".join(line for line in text.splitlines()
                     if not line.strip().startswith(("restart", "threads", "checkpoint_")))



# --- what the solver leaves in its case directory (docs/design.md, "Solver output") -------------
def read_history_csv(case_dir: Path) -> pd.DataFrame:
    """history.csv as far as the solver flushed it (empty if it wrote none)."""
    import pandas as pd

    path = Path(case_dir, "history.csv")
    return pd.read_csv(path) if path.exists() and path.stat().st_size else pd.DataFrame()


_NU_TILDE_TAG = b"NUTILDE1"  # solution.bin trailer of model = sa (solver/src/io.cpp NUT_TAG)


def read_solution(case_dir: Path) -> np.ndarray:
    """solution.bin: int64 n_cells, then n_cells x (rho, u, v, w, p) (a model = sa trailer follows:
    read_nu_tilde)."""
    import numpy as np

    raw = Path(case_dir, "solution.bin").read_bytes()
    n = int(np.frombuffer(raw[:8], dtype=np.int64)[0])
    return np.frombuffer(raw[8:], dtype=np.float64, count=5 * n).reshape(n, 5)


def read_nu_tilde(case_dir: Path) -> np.ndarray | None:
    """nu_tilde per cell (mesh element order) from the trailer of solution.bin: the 8 bytes
    NUTILDE1, then n_cells float64. None for a file without one (model != sa, older solvers)."""
    import numpy as np

    raw = Path(case_dir, "solution.bin").read_bytes()
    n = int(np.frombuffer(raw[:8], dtype=np.int64)[0])
    start = 8 + 40 * n
    if raw[start:start + 8] != _NU_TILDE_TAG:
        return None
    return np.frombuffer(raw, dtype=np.float64, count=n, offset=start + 8)


def read_surface(case_dir: Path) -> pd.DataFrame:
    """surface.csv: one row per wall face (centre xc, yc, zc, Cp, ...)."""
    import pandas as pd

    return pd.read_csv(Path(case_dir, "surface.csv"))


def cell_centroids(mesh_path: Path) -> np.ndarray:
    """Vertex-average centroids of the volume cells, in the solver's element order."""
    import meshio
    import numpy as np

    mesh = meshio.read(mesh_path)
    centres = [mesh.points[block.data].mean(axis=1) for block in mesh.cells if block.dim == 3]
    return np.concatenate(centres)
