"""What a result says about where it came from: the history attributes and case.json.

Every history file carries the same attributes (docs/design.md, "History file") whether a
solver, an import or the synthetic linear model made it; `history_attributes` is the one place
that lists them.
"""
from __future__ import annotations

import functools
import hashlib
import math
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fosc import __version__
from fosc.io import write_json_atomic

if TYPE_CHECKING:
    from fosc.adapter import CaseJob
    from fosc.spec import CaseSpec


#: the source tree fosc runs from: a git checkout with an editable install (make setup)
SOURCE_ROOT = Path(__file__).resolve().parent.parent


def code_state(exclude: Sequence[str] = ()) -> dict[str, str]:
    """The commit of the checkout fosc runs from ("unknown" if it is not one) and a short hash of
    its uncommitted changes to tracked files outside `exclude` ("" if none)."""
    if not (SOURCE_ROOT / ".git").exists() or not (SOURCE_ROOT / "pyproject.toml").exists():
        return {"commit": "unknown", "uncommitted_changes": ""}

    def git(*args: str) -> str:
        out = subprocess.run(["git", *args], cwd=SOURCE_ROOT, capture_output=True, text=True)
        return out.stdout if out.returncode == 0 else ""

    diff = git("diff", "HEAD", "--", ".", *(f":(exclude){p}" for p in exclude))
    return {"commit": git("rev-parse", "HEAD").strip() or "unknown",
            "uncommitted_changes": hashlib.sha256(diff.encode()).hexdigest()[:12] if diff else ""}


@functools.cache
def fosc_commit() -> str:
    """The history attribute `fosc_commit`: commit, "+" and the changes' hash when the code differed.
    Once per process: the Python code that runs is what was imported, whatever is edited later (and
    every history written, or built only to be fitted, would otherwise run git twice)."""
    state = code_state(exclude=("docs",))
    return state["commit"] + (f"+{state['uncommitted_changes']}" if state["uncommitted_changes"] else "")


def history_attributes(*, case: str, mode: str, alpha0: float, amplitude: float, omega: float,
                       velocity: float, reference_length: float, reference_area: float,
                       moment_reference, cycles, steps_per_cycle, transient_cycles,
                       solver: str, solver_version: str, source: str, case_spec: Any,
                       frequency_hz: float | None = None, reduced_frequency: float | None = None,
                       mesh_hash: str = "", started: str = "", finished: str = "",
                       **extra: Any) -> dict[str, Any]:
    """Root attributes of a history file. The frequency in Hz and the reduced frequency follow
    from omega unless the caller has them (an import's estimate, a spec's k); angles in rad."""
    attrs = {
        "case": case, "mode": mode, "alpha0": alpha0, "amplitude": amplitude, "omega": omega,
        "frequency_hz": omega / (2.0 * math.pi) if frequency_hz is None else frequency_hz,
        "reduced_frequency": (omega * reference_length / (2.0 * velocity) if reduced_frequency is None
                              else reduced_frequency),
        "velocity": velocity,
        "reference_length": reference_length, "reference_area": reference_area,
        "moment_reference": np.asarray(moment_reference, dtype=float),
        "cycles": cycles, "steps_per_cycle": steps_per_cycle, "transient_cycles": transient_cycles,
        "solver": solver, "solver_version": solver_version, "fosc_version": __version__,
        "fosc_commit": fosc_commit(),
        "mesh_hash": mesh_hash, "case_spec": case_spec,
        "started": started, "finished": finished, "source": source,
    }
    attrs.update(extra)
    return attrs


def solver_history_attributes(spec: CaseSpec, job: CaseJob, solver_version: str, started: str,
                              finished: str) -> dict[str, Any]:
    """The attributes of a history a solver run produced; a steady case has no amplitude,
    frequency or cycles."""
    steady = not job.unsteady
    m = spec.motion
    return history_attributes(
        case=job.name, mode=job.mode, alpha0=job.alpha0,
        amplitude=0.0 if steady else math.radians(m.amplitude_deg), omega=0.0 if steady else spec.omega,
        velocity=job.flow.velocity, reference_length=job.reference_length,
        reference_area=job.reference_area, moment_reference=job.moment_reference,
        cycles=0 if steady else m.cycles, steps_per_cycle=0 if steady else m.steps_per_cycle,
        transient_cycles=0 if steady else m.transient_cycles, solver=spec.solver.name,
        solver_version=solver_version, source="solver", case_spec=spec.to_json(),
        mesh_hash=job.mesh.hash, started=started, finished=finished,
        mach=job.flow.mach, mesh_level=spec.mesh.level, mesh_cells=int(job.mesh.n_cells),
        body=spec.body.kind, flow_model=job.flow.model)


def write_case_json(job: CaseJob, spec: CaseSpec, extra: dict[str, Any]) -> None:
    """study/cases/<case>/case.json: what the case ran with and how far it got."""
    info = {
        "case": job.name, "mode": job.mode, "alpha0_deg": spec.motion.alpha_deg,
        "solver": spec.solver.name, "fosc_version": __version__,
        "mesh": {"hash": job.mesh.hash, "su2": str(job.mesh.su2), "n_cells": int(job.mesh.n_cells),
                 "level": spec.mesh.level},
        "flow": {"mach": job.flow.mach, "velocity": job.flow.velocity, "p": job.flow.p, "T": job.flow.T,
                 "rho": job.flow.rho, "model": job.flow.model},
        "reference": {"length": job.reference_length, "area": job.reference_area,
                      "moment_point": list(job.moment_reference)},
        "boundary_conditions": job.boundary_conditions, "threads": job.threads,
        "n_steps": job.n_steps, "dt": job.dt,
        "spec": spec.to_dict(), "source_spec": spec.source, **extra,
    }
    write_json_atomic(job.case_dir / "case.json", info)
