"""The solver-adapter contract and the registry of adapters by name.

One hierarchy, one override point: a solver (or a new way to launch one: MPI, a batch queue)
implements `prepare` and `launch`; everything before (spec, mesh, motion) and after (history
file, fit) is shared and knows nothing about the solver.

The core never imports an adapter. The outer layer registers them (`fosc.solver_adapters`
does on import, lazily: an adapter's module is loaded when it is first asked for), and the
core looks them up here by the name a case spec gives.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, ClassVar

from fosc.errors import FoscError
from fosc.flow import FlowState

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd
    from pydantic import BaseModel

    from fosc.motion import Kinematics

Progress = Callable[[int, int, float], None]  # (step, total steps, residual)

#: the solver of a case spec that names none
DEFAULT_SOLVER = "bundled"


@dataclass
class CaseJob:
    """Everything a solver needs for one case; built by fosc.case from the validated spec."""

    name: str
    mode: str
    alpha0: float  # rad
    case_dir: Path
    mesh: Any  # fosc.mesh.MeshResult
    flow: FlowState
    reference_length: float  # m
    reference_area: float  # m^2
    moment_reference: tuple[float, float, float]  # m, mesh frame
    kinematics: Kinematics
    times: np.ndarray  # time levels t_0..t_N (empty for steady)
    #: time steps of the transient cycles ([motion] transient_cycles, which the fit drops) but their
    #: last quarter cycle: the solver's inner_transient_steps, stopped at inner_tol_transient
    transient_steps: int = 0
    solver_settings: dict[str, Any] = field(default_factory=dict)
    boundary_conditions: dict[str, str] = field(default_factory=dict)  # marker -> bc type
    threads: int = 2
    processes: int = 1
    spec_json: str = "{}"
    #: linearised frequency domain (fosc/lfd.py): the modes' frame amplitudes (lfd.lfd_modes_table);
    #: the job is then the steady solve at the mean condition followed by one linear solve per mode
    lfd_modes: pd.DataFrame | None = None
    #: LFD: skip the linear solves unless the steady start converged (--method auto)
    lfd_require_steady: bool = False

    @property
    def free_stream_velocity(self) -> np.ndarray:
        import numpy as np

        V, a = self.flow.velocity, self.alpha0
        return np.array([V * np.cos(a), 0.0, V * np.sin(a)])

    @property
    def unsteady(self) -> bool:
        return self.mode != "steady"

    @property
    def n_steps(self) -> int:
        return max(len(self.times) - 1, 0)

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0]) if len(self.times) > 1 else 0.0


@dataclass
class RawHistory:
    """What a solver produced, before the study layer adds the motion signals."""

    data: pd.DataFrame  # at least time, Cm, CN, CA, res_final, inner_iters
    solver_version: str
    complete: bool
    message: str = ""
    #: LFD jobs: one row per mode, the columns of the solver's lfd_result.csv (fosc.lfd.read_result)
    lfd: pd.DataFrame | None = None
    #: solver facts recorded as history attributes (bundled: steady_status, steady_iterations, ...)
    attrs: dict[str, Any] = field(default_factory=dict)


class SolverAdapter(ABC):
    """Base of every solver adapter. `launch` is the single override point for how a solver runs."""

    name: ClassVar[str]
    description: ClassVar[str] = ""
    #: the model of [solver.settings] (pydantic, extra keys forbidden); None: no settings
    settings_model: ClassVar[type[BaseModel] | None] = None
    #: files in the case directory that let a run resume; `--force` removes them
    resume_files: ClassVar[tuple[str, ...]] = ()
    #: runs CaseJob.lfd_modes (the linearised frequency domain, docs/lfd.md)
    supports_lfd: ClassVar[bool] = False
    #: a finished run resumes from its checkpoint when only its step count grows, so the time
    #: domain can run cycle by cycle and stop early (fosc.case; [motion] periodic_tol)
    extends_runs: ClassVar[bool] = False
    #: marker -> boundary-condition kind where this solver's best choice differs from the kind the
    #: marker is named after (fosc/spec/models.py DEFAULT_BCS); the case spec's rules come first
    default_boundary_conditions: ClassVar[dict[str, str]] = {}

    @abstractmethod
    def available(self) -> tuple[bool, str]:
        """(found, version string or what to install)."""

    @abstractmethod
    def prepare(self, job: CaseJob) -> Path:
        """Render the case directory; return it."""

    @abstractmethod
    def launch(self, job: CaseJob, progress: Progress | None = None) -> RawHistory:
        """Run the prepared case as a subprocess and read its history."""

    def partial_history(self, job: CaseJob) -> pd.DataFrame | None:
        """After an interrupt: the rows the solver flushed so far (None: it keeps none)."""
        return None

    def check_available(self) -> str:
        ok, info = self.available()
        if not ok:
            raise FoscError(f"solver {self.name!r} is not available: {info}",
                            "run `fosc doctor` to see which solvers are installed")
        return info

    def run(self, job: CaseJob, progress: Progress | None = None) -> RawHistory:
        self.check_available()
        self.prepare(job)
        return self.launch(job, progress)


# --- the registry -----------------------------------------------------------------------------
_LOADERS: dict[str, Callable[[], type[SolverAdapter]]] = {}
_CLASSES: dict[str, type[SolverAdapter]] = {}


def register_adapter(name: str, adapter: type[SolverAdapter] | Callable[[], type[SolverAdapter]]) -> None:
    """Make a solver known by name: its class, or a function returning it (loaded on first use)."""
    if isinstance(adapter, type):
        _CLASSES[name] = adapter
        _LOADERS[name] = lambda: adapter
    else:
        _CLASSES.pop(name, None)
        _LOADERS[name] = adapter


def registry_modules() -> tuple[str, ...]:
    """The modules whose import registered the known solvers: another process (a Dask worker)
    imports them to know the same solvers as this one."""
    mods = (loader.__module__ if loader.__module__ != __name__ else getattr(_CLASSES.get(name), "__module__", None)
            for name, loader in _LOADERS.items())
    return tuple(dict.fromkeys(m for m in mods if m and m != __name__))


def adapter_names() -> tuple[str, ...]:
    """The registered solver names, in registration order."""
    return tuple(_LOADERS)


def adapter_class(name: str) -> type[SolverAdapter]:
    """The adapter class of a registered solver; FoscError naming the choices otherwise."""
    if name not in _LOADERS:
        known = ", ".join(_LOADERS) or "none registered: import fosc.solver_adapters"
        raise FoscError(f"unknown solver {name!r} (allowed: {known})", "run `fosc doctor` to list the solvers")
    if name not in _CLASSES:
        _CLASSES[name] = _LOADERS[name]()
    return _CLASSES[name]


def get_adapter(name: str) -> SolverAdapter:
    return adapter_class(name)()
