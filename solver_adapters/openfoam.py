"""OpenFOAM (v1912, Debian package `openfoam`) as a second solver: Euler flow on a rigidly moving mesh.

Two stages, each an OpenFOAM case below the fosc case directory:

* ``init/``   the steady state on the static mesh (rhoPimpleFoam with local time stepping, or
  rhoCentralFoam time-marched); for mode "steady" this is the whole run and its history,
* ``motion/`` the time-accurate run on the moving mesh (solidBody, tabulated6DoFMotion sampled at
  fosc's time levels: rotation theta about the pivot plus the pivot translation), started from the
  last time of ``init/`` (a sudden start at supersonic speed is not robust).

Force coefficients are computed here from the ``forces`` function object (force and moment about
the t = 0 pivot, inertial frame), not from ``forceCoeffs``: the moment is moved to the current
pivot, M_p = M_0 - (p(t) - p_0) x F, both are rotated into body axes with R(theta)^T and scaled
in fosc's convention (docs/design.md).
"""
from __future__ import annotations

import hashlib
import math
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from fosc.errors import FoscError, SolverError
from fosc.motion import rotation

from .base import (CaseJob, Progress, RawHistory, SolverAdapter, render_template, render_text, stream_subprocess,
                   write_atomic)

#: universal gas constant as OpenFOAM v1912 uses it (J/(kmol K)): molWeight = RR / R_gas
OPENFOAM_RR = 8314.47
INSTALL_HINT = ("install with: apt-get install -y openfoam  (Debian 12 / Ubuntu: OpenFOAM v1912 with "
                "gmshToFoam, rhoPimpleFoam, rhoCentralDyMFoam; programs land in /usr/bin)")
REQUIRED_PROGRAMS = ("gmshToFoam", "foamDictionary", "rhoPimpleFoam", "rhoCentralFoam", "rhoCentralDyMFoam",
                     "decomposePar", "reconstructPar")
FIELDS = ("p", "U", "T")
BC_KINDS = ("wall", "symmetry", "farfield", "outflow")


class OpenFOAMSettings(BaseModel):
    """[solver.settings] of a case spec when solver = "openfoam"."""

    model_config = ConfigDict(extra="forbid")
    #: rhoCentralDyMFoam: explicit central-upwind (Kurganov), sub-steps at max_co, forces resampled
    #: onto fosc's time levels; reproduces the thin-plate damping (docs/openfoam.md).
    #: rhoPimpleFoam: implicit, pressure-based (transonic), one time step per fosc time level;
    #: fast, right static derivatives, but its damping derivatives were far off (docs/openfoam.md).
    solver: Literal["rhoCentralDyMFoam", "rhoPimpleFoam"] = "rhoCentralDyMFoam"
    # steady initial state
    init_iterations: int = Field(400, ge=1, description="rhoPimpleFoam: local-time-stepping iterations")
    init_max_co: float = Field(2.0, gt=0, description="rhoPimpleFoam: Courant number of the local time step")
    init_chord_transits: float = Field(8.0, gt=0, description="rhoCentral: physical time of the start, in L/V")
    #: the impulsive start of a uniform supersonic flow expands to near vacuum behind a blunt base
    #: (the ANF: negative T after ~40 explicit steps with vanLeer); upwind reconstruction survives
    #: it, but on the ANF the switch to second order still failed after 1 L/V (docs/openfoam.md).
    #: Off by default: the plate verification ran without it.
    #: "bundled": the steady state comes from the bundled solver on the same mesh (its solution
    #: mapped cell by cell), then rhoCentralFoam continues it for init_chord_transits L/V so the
    #: oscillation starts from OpenFOAM's own discrete steady state. For bodies with a blunt base
    #: (the ANF), where OpenFOAM's impulsive start fails (docs/openfoam.md).
    init_source: Literal["openfoam", "bundled"] = "openfoam"
    #: time directories of the motion stage every this many time levels (the last two are kept):
    #: an interrupted run resumes from the newest one when its inputs are unchanged
    checkpoint_levels: int = Field(20, ge=1)
    init_first_order_transits: float = Field(
        0.0, ge=0, description="rhoCentral: first part of the steady start with first-order (upwind) "
        "reconstruction, in L/V; the rest of init_chord_transits is second order (0 = off)")
    # rhoPimpleFoam time steps
    ddt_scheme: Literal["backward", "Euler", "CrankNicolson 0.9"] = "backward"
    n_outer_correctors: int = Field(8, ge=1, description="PIMPLE outer iterations per time step (maximum)")
    outer_tol: float = Field(1e-5, gt=0, lt=1, description="stop the outer loop at this initial p residual")
    n_correctors: int = Field(2, ge=1)
    n_non_orthogonal_correctors: int = Field(0, ge=0)
    p_rel_tol: float = Field(0.01, ge=0, lt=1)
    convection_scheme: Literal["limitedLinear", "vanLeer"] = "limitedLinear"
    # rhoCentralDyMFoam
    max_co: float = Field(0.4, gt=0, le=1, description="rhoCentral: Courant number of the explicit steps")
    flux_scheme: Literal["Kurganov", "Tadmor"] = "Kurganov"
    #: rhoCentral cell gradients behind the limited reconstruction: "cell_limited" (cellLimited Gauss
    #: linear 1) keeps the reconstructed face values within the neighbours' range; on the ANF's
    #: tetrahedra at the fin tips plain Gauss linear drove T negative within 50 steps even from the
    #: bundled steady state (docs/openfoam.md). The plate verification ran with "linear".
    gradient: Literal["linear", "cell_limited"] = "linear"
    #: rhoCentral TVD limiter of the reconstruction (rho, T; U with its V variant). Minmod, with the
    #: Tadmor flux and cell_limited gradients, held T above 90 K in the ANF's base corners where
    #: vanLeer/Kurganov expanded to negative T (docs/openfoam.md).
    limiter: Literal["vanLeer", "Minmod", "vanAlbada"] = "vanLeer"
    # MPI
    np: int | None = Field(None, ge=1, description="MPI processes (default: the job's processes)")
    decompose_method: Literal["simple", "hierarchical"] = "hierarchical"
    #: farfield: "fixed" = U, p, T of the free stream (exact for a supersonic farfield ahead of the
    #: body's Mach waves); "freestream" = freestreamVelocity/freestreamPressure (in/outflow switching)
    farfield: Literal["auto", "fixed", "freestream"] = "auto"
    #: wall U: "moving_wall" = movingWallVelocity (the wall's whole velocity: a no-slip value, which
    #: the inviscid scheme sees in its gradients); "slip" = fixedNormalInletOutletVelocity with the
    #: normal part from movingWallVelocity (the mesh flux) and a zero-gradient tangential part.
    #: "slip" removes rhoCentral's 10 kHz Cm ringing on the plate (docs/openfoam.md); the plate
    #: verification of the default ran with "moving_wall".
    wall_velocity: Literal["moving_wall", "slip"] = "moving_wall"
    #: 2-D one-cell-thick meshes get `empty` on the symmetry faces: None = decide from the mesh
    two_d: bool | None = None


# --------------------------------------------------------------------------------------------
def _which(program: str) -> str | None:
    return shutil.which(program)


def _env() -> dict[str, str]:
    # yield_when_idle: ranks waiting on a halo exchange give the core up instead of spinning, which
    # made two MPI runs side by side on 2 cores (a test beside a benchmark) ~5x slower
    env = {"WM_PROJECT_DIR": os.environ.get("WM_PROJECT_DIR", "/usr/share/openfoam"),
           "FOAM_SIGFPE": "1", "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
           "OMPI_MCA_mpi_yield_when_idle": "1"}
    return env


def _run(cmd: list[str], cwd: Path, log: Path, on_line=None) -> None:
    rc = stream_subprocess(cmd, cwd, log, on_line, env=_env())
    if rc != 0:
        tail = _tail(log)
        raise SolverError(f"{cmd[0]} failed with exit code {rc} in {cwd}: {tail}",
                          f"see {log}", exit_code=3)


def _tail(log: Path, n: int = 30) -> str:
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    fatal = [i for i, line in enumerate(lines) if "FATAL" in line or "rror" in line]
    if fatal:
        return " ".join(line.strip() for line in lines[fatal[-1]:fatal[-1] + 6] if line.strip())
    return " ".join(line.strip() for line in lines[-3:])


def _time_dirs(case: Path) -> list[tuple[float, Path]]:
    out = []
    for d in case.iterdir() if case.exists() else []:
        if d.is_dir():
            try:
                out.append((float(d.name), d))
            except ValueError:
                pass
    return sorted(out)


def _split(n: int, two_d: bool) -> tuple[int, int, int]:
    """Decomposition counts (nx, ny, nz) for n subdomains; y is never split in 2-D."""
    if two_d:
        nz = max(d for d in range(1, int(math.isqrt(n)) + 1) if n % d == 0)
        return (n // nz, 1, nz)
    best = (n, 1, 1)
    for a in range(1, n + 1):
        for b in range(1, n // a + 1):
            if n % (a * b) == 0:
                c = n // (a * b)
                if max(a, b, c) < max(best):
                    best = (a, b, c)
    return best


# --------------------------------------------------------------------------------------------
def parse_boundary(text: str) -> dict[str, dict[str, str]]:
    """Patches of a constant/polyMesh/boundary file: name -> {key: value} (flat entries only)."""
    body = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    body = re.sub(r"//[^\n]*", "", body)
    body = re.sub(r"FoamFile\s*\{[^}]*\}", "", body)
    start = body.index("(")
    patches = {}
    for m in re.finditer(r"([A-Za-z_][\w.:-]*)\s*\{([^}]*)\}", body[start:]):
        entries = {}
        for e in m.group(2).split(";"):
            parts = e.split(None, 1)
            if len(parts) == 2:
                entries[parts[0]] = parts[1].strip()
        patches[m.group(1)] = entries
    return patches


def retype_patches(boundary: Path, types: dict[str, str]) -> None:
    """Set `type` of each named patch (and drop gmshToFoam's physicalType) in the boundary file.

    Edits the text in place without reformatting: the patch blocks are flat dictionaries."""
    text = boundary.read_text()

    def repl(m: re.Match) -> str:
        name, block = m.group(1), m.group(2)
        if name not in types:
            return m.group(0)
        block = re.sub(r"\n\s*physicalType\s+[^;]*;", "", block)
        block = re.sub(r"(\btype\s+)[^;]*;", lambda mm: mm.group(1) + types[name] + ";", block, count=1)
        return f"{name}\n    {{{block}}}"

    head, sep, tail = text.partition("(")  # the list of patches starts after the count
    new_tail = re.sub(r"([A-Za-z_][\w.:-]*)\s*\{([^}]*)\}", repl, tail)
    missing = set(types) - set(parse_boundary(text))
    if missing:
        raise FoscError(f"mesh has no patches {sorted(missing)} (boundary {boundary})",
                        "the physical groups of the mesh must be wall/symmetry/farfield/outflow")
    tmp = boundary.with_suffix(".tmp")
    tmp.write_text(head + sep + new_tail)
    os.replace(tmp, boundary)


def read_foam_table(path: Path) -> np.ndarray:
    """A function-object .dat file (`#` comments; parentheses ignored) as a 2-D float array."""
    rows = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        vals = line.replace("(", " ").replace(")", " ").split()
        try:
            rows.append([float(v) for v in vals])
        except ValueError:
            continue
    if not rows:
        return np.zeros((0, 0))
    width = min(len(r) for r in rows)
    return np.array([r[:width] for r in rows])


_INTERNAL = re.compile(r"internalField\s+(uniform\s+[^;]*|nonuniform\s+List<(scalar|vector)>\s*(\d+)\s*\((.*?)\)\s*);",
                       re.S)


def read_internal_field(path: Path) -> np.ndarray:
    """The nonuniform internalField of an ASCII volScalarField / volVectorField: (n,) or (n, 3)."""
    m = _INTERNAL.search(path.read_text())
    if not m or not m.group(3):
        raise FoscError(f"{path}: no nonuniform ASCII internalField", "write the field with writeFormat ascii")
    vals = np.array(m.group(4).replace("(", " ").replace(")", " ").split(), dtype=float)
    n = int(m.group(3))
    return vals.reshape(n, 3) if m.group(2) == "vector" else vals.reshape(n)


def write_internal_field(path: Path, values: np.ndarray) -> None:
    """Replace the internalField of a rendered field file by the given cell values (atomically)."""
    values = np.asarray(values, float)
    if values.ndim == 2:
        body = "\n".join(f"({a:.12g} {b:.12g} {c:.12g})" for a, b, c in values)
        kind = "vector"
    else:
        body = "\n".join(f"{v:.12g}" for v in values)
        kind = "scalar"
    text = path.read_text()
    field = f"internalField   nonuniform List<{kind}>\n{len(values)}\n(\n{body}\n)\n;"
    new, count = _INTERNAL.subn(lambda _m: field, text, count=1)
    if count != 1:
        raise FoscError(f"{path}: no internalField entry to replace", "this is a bug in the adapter's templates")
    write_atomic(path, new)


def read_forces(case: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, total force (n,3), total moment about CofR (n,3)) from postProcessing/forces/.

    Rows of later restarts (start-time directories) replace the overlapping rows of earlier ones."""
    root = case / "postProcessing" / "forces"
    if not root.exists():
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    pieces = []
    for _, d in _time_dirs(root):
        if (d / "force.dat").exists() and (d / "moment.dat").exists():
            f, m = read_foam_table(d / "force.dat"), read_foam_table(d / "moment.dat")
            n = min(len(f), len(m))
            if n:
                pieces.append((f[:n, 0], f[:n, 1:4], m[:n, 1:4]))
        elif (d / "forces.dat").exists():  # older layout: ((p) (v) (por)) ((p) (v) (por))
            a = read_foam_table(d / "forces.dat")
            if len(a):
                F = a[:, 1:4] + a[:, 4:7]
                M = a[:, 10:13] + a[:, 13:16]
                pieces.append((a[:, 0], F, M))
    if not pieces:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
    t, F, M = pieces[0]
    for t2, F2, M2 in pieces[1:]:
        keep = t < (t2[0] if len(t2) else np.inf)
        t, F, M = np.concatenate([t[keep], t2]), np.vstack([F[keep], F2]), np.vstack([M[keep], M2])
    return t, F, M


def body_coefficients(job: CaseJob, t: np.ndarray, F: np.ndarray, M0: np.ndarray) -> pd.DataFrame:
    """fosc coefficients from inertial force and moment about the t = 0 pivot (docs/design.md)."""
    k = job.kinematics
    qS = job.flow.dynamic_pressure * job.reference_area / job.mesh.symmetry_factor
    L = job.reference_length
    if job.unsteady and len(t):
        theta = np.asarray(k.theta(t), float) * np.ones_like(t)
        h = k.h(t)
    else:
        theta, h = np.zeros_like(t), np.zeros_like(t)
    d = h[:, None] * k.normal[None, :]
    M = M0 - np.cross(d, F)
    cols: dict[str, Any] = {k_: np.empty(len(t)) for k_ in ("CA", "CY", "CN", "Cl", "Cm", "Cn")}
    for i in range(len(t)):
        Rt = rotation(theta[i]).T
        fb, mb = Rt @ F[i], Rt @ M[i]
        cols["CA"][i], cols["CY"][i], cols["CN"][i] = fb / qS
        cols["Cl"][i], cols["Cm"][i], cols["Cn"][i] = mb / (qS * L)
    return pd.DataFrame({"time": t, **cols})


class _LogParser:
    """Per time step of an OpenFOAM solver log: time, outer iterations, residuals; feeds progress."""

    def __init__(self, total: int, to_step, progress: Progress | None):
        self.total, self.to_step, self.progress = total, to_step, progress
        self.rows: list[dict[str, float]] = []
        self.cur: dict[str, float] | None = None
        self.errors: list[str] = []
        self.last_step = -1

    def _close(self) -> None:
        if self.cur is not None:
            self.rows.append(self.cur)
            step = self.to_step(self.cur["time"])
            if self.progress is not None and step != self.last_step:  # explicit sub-steps: once per level
                res = self.cur["res_final"]
                self.progress(step, self.total, res if res == res else 0.0)
            self.last_step = step
        self.cur = None

    def __call__(self, line: str) -> None:
        s = line.strip()
        if s.startswith("Time = "):
            self._close()
            try:
                self.cur = {"time": float(s.split()[2]), "inner_iters": 0, "res_initial": math.nan,
                            "res_final": math.nan}
            except (IndexError, ValueError):
                self.cur = None
        elif self.cur is not None and "Solving for" in s and "Initial residual" in s:
            m = re.search(r"Solving for (\w+), Initial residual = ([-+.\deE]+), Final residual = ([-+.\deE]+)", s)
            if m:
                field, r0 = m.group(1), float(m.group(2))
                if field in ("p", "rho"):
                    # first p solve of an outer iteration = the outer iteration's residual
                    if field == "p" and not self.cur.get("_in_outer"):
                        self.cur["inner_iters"] += 1
                        self.cur["_in_outer"] = 1
                        if math.isnan(self.cur["res_initial"]):
                            self.cur["res_initial"] = r0
                        self.cur["res_final"] = r0
                elif field.startswith("U") or field in ("e", "h"):
                    self.cur["_in_outer"] = 0
        elif s.startswith("ExecutionTime") and self.cur is not None:
            self.cur.pop("_in_outer", None)
        elif "FOAM FATAL" in s or "Floating point exception" in s or "nan" == s.lower():
            self.errors.append(s)

    def finish(self) -> pd.DataFrame:
        self._close()
        rows = [{k: v for k, v in r.items() if not k.startswith("_")} for r in self.rows]
        return pd.DataFrame(rows, columns=["time", "inner_iters", "res_initial", "res_final"])


# --------------------------------------------------------------------------------------------
class OpenFOAMAdapter(SolverAdapter):
    name: ClassVar[str] = "openfoam"
    description: ClassVar[str] = "OpenFOAM v1912 (rhoPimpleFoam / rhoCentralDyMFoam) on a rigidly moving mesh"
    settings_model: ClassVar[type[BaseModel]] = OpenFOAMSettings

    # ---- availability -----------------------------------------------------------------------
    def available(self) -> tuple[bool, str]:
        missing = [p for p in REQUIRED_PROGRAMS if _which(p) is None]
        if missing:
            return False, f"OpenFOAM programs not found ({', '.join(missing)}); {INSTALL_HINT}"
        version = "OpenFOAM"
        try:
            out = subprocess.run(["foamDictionary", "-help"], capture_output=True, text=True, timeout=60,
                                 env={**os.environ, **_env()})
            m = re.search(r"OpenFOAM-?\s*v?(\d{4}|\d+\.\d+)", out.stdout + out.stderr) or \
                re.search(r"Version:\s*v?(\S+)", out.stdout + out.stderr)
            if m:
                version = f"OpenFOAM v{m.group(1)}"
        except (OSError, subprocess.SubprocessError):
            pass
        if version == "OpenFOAM":
            try:
                pkg = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "openfoam"], capture_output=True,
                                     text=True, timeout=30).stdout
                if pkg:
                    version = f"OpenFOAM v{pkg.split('.')[0]}"
            except (OSError, subprocess.SubprocessError):
                pass
        return True, version

    # ---- case ---------------------------------------------------------------------------------
    def settings(self, job: CaseJob) -> OpenFOAMSettings:
        return OpenFOAMSettings(**job.solver_settings)

    def n_procs(self, job: CaseJob) -> int:
        s = self.settings(job)
        return int(s.np if s.np is not None else max(job.processes, 1))

    def is_two_d(self, job: CaseJob) -> bool:
        s = self.settings(job)
        if s.two_d is not None:
            return s.two_d
        span = getattr(job.mesh, "span", None)
        return float(getattr(job.mesh, "symmetry_factor", 2)) == 1.0 and span is not None and \
            0 < float(span) <= 0.5 * job.reference_length

    def patch_kinds(self, job: CaseJob, names: list[str]) -> dict[str, str]:
        """Patch name -> kind for the field templates: wall, farfield, outflow, empty, symmetryPlane."""
        bcs = dict(job.boundary_conditions or {})
        kinds = {}
        for name in names:
            kind = bcs.get(name, name if name in BC_KINDS else None)
            if kind is None:
                raise FoscError(f"OpenFOAM adapter: no boundary condition for mesh patch {name!r}",
                                f"give one of {', '.join(BC_KINDS)} for it in the case spec")
            if kind == "symmetry":
                kind = "empty" if self.is_two_d(job) else "symmetryPlane"
            if kind not in ("wall", "farfield", "outflow", "empty", "symmetryPlane"):
                raise FoscError(f"OpenFOAM adapter: unsupported boundary condition {kind!r} for {name!r}",
                                f"use one of {', '.join(BC_KINDS)}")
            kinds[name] = kind
        return kinds

    def init_phases(self, job: CaseJob) -> list[tuple[float, bool]]:
        """rhoCentral steady start: (end time, first order) of each run; rhoPimpleFoam: one run."""
        s = self.settings(job)
        L, V = job.reference_length, job.flow.velocity
        end = s.init_chord_transits * L / V
        t1 = min(s.init_first_order_transits, s.init_chord_transits) * L / V
        if s.solver == "rhoPimpleFoam" or t1 <= 0:
            return [(end, False)]
        if t1 >= end * (1 - 1e-9):
            return [(end, True)]
        return [(t1, True), (end, False)]

    def context(self, job: CaseJob, stage: str, patches: dict[str, str],
                phase: int | None = None) -> dict[str, Any]:
        """Template variables; `phase` = index into init_phases() for a rhoCentral steady start
        (None: the last phase, which prepare() renders)."""
        s = self.settings(job)
        fl = job.flow
        central = s.solver == "rhoCentralDyMFoam"
        L, V = job.reference_length, fl.velocity
        np_ = self.n_procs(job)
        ctx: dict[str, Any] = dict(
            job=job, settings=s, stage=stage, family=s.solver, patches=patches,
            wall_patches=[n for n, k in patches.items() if k == "wall"],
            u_inf=[float(x) for x in job.free_stream_velocity],
            cp=fl.gamma * fl.gas_constant / (fl.gamma - 1.0), mol_weight=OPENFOAM_RR / fl.gas_constant,
            farfield_fixed=(s.farfield == "fixed" or (s.farfield == "auto" and fl.mach > 1.0)),
            np=np_, split=_split(np_, self.is_two_d(job)), moving=False, lts=False,
            n_outer=1, ddt_scheme=s.ddt_scheme, adjust_time_step=False, max_co=s.max_co, purge_write=0,
            write_control="timeStep", start_from="startTime", first_order=False,
        )
        if stage == "init":
            if central:
                phases = self.init_phases(job)
                i = len(phases) - 1 if phase is None else phase
                end, first_order = phases[i]
                start = phases[i - 1][0] if i > 0 else 0.0
                ctx.update(application="rhoCentralFoam", end_time=end, delta_t=1e-4 * L / V,
                           adjust_time_step=True, max_delta_t=end - start, write_control="adjustableRunTime",
                           write_interval=end - start, first_order=first_order,
                           start_from="latestTime" if i > 0 else "startTime")
            else:
                ctx.update(application="rhoPimpleFoam", end_time=float(s.init_iterations), delta_t=1.0,
                           max_delta_t=1.0, write_interval=s.init_iterations, lts=True, ddt_scheme="localEuler",
                           n_outer=1)
        else:
            end, dt = float(job.times[-1]), job.dt
            # checkpoints every checkpoint_levels levels, the newest two kept: launch() resumes
            # from the latest time (startFrom latestTime is the start itself while only 0/ exists)
            every = min(s.checkpoint_levels, len(job.times) - 1)
            ctx.update(start_from="latestTime", purge_write=2, moving=True)
            if central:
                ctx.update(application="rhoCentralDyMFoam", end_time=end, delta_t=min(dt, 1e-3 * L / V),
                           adjust_time_step=True, max_delta_t=dt, write_control="adjustableRunTime",
                           write_interval=every * dt)
            else:
                ctx.update(application="rhoPimpleFoam", end_time=end, delta_t=dt, max_delta_t=dt,
                           write_interval=every, n_outer=s.n_outer_correctors)
        return ctx

    def motion_rows(self, job: CaseJob, beyond_end: bool = True) -> list[dict[str, float]]:
        """Rows of the motion table at fosc's time levels; with beyond_end one more level after the
        last: the explicit run's final sub-step can overshoot endTime by a rounding error, and
        tabulated6DoFMotion stops with a fatal error at any time past its table."""
        times = np.append(job.times, job.times[-1] + job.dt) if beyond_end and len(job.times) > 1 else job.times
        table = job.kinematics.table(times)
        return [dict(time=float(r.time), dx=float(r.dx), dy=float(r.dy), dz=float(r.dz),
                     theta_deg=math.degrees(float(r.theta))) for r in table.itertuples()]

    def render_stage(self, job: CaseJob, stage: str, patches: dict[str, str]) -> Path:
        case = job.case_dir / stage
        ctx = self.context(job, stage, patches)
        tdir = self.template_dir
        for name in ("system/controlDict", "system/fvSchemes", "system/fvSolution", "system/decomposeParDict",
                     "constant/thermophysicalProperties", "constant/turbulenceProperties",
                     "constant/dynamicMeshDict", "0/U", "0/p", "0/T"):
            render_template(tdir, name + ".j2", case / name, ctx)
        if ctx["moving"]:
            render_template(tdir, "constant/motion6DoF.dat.j2", case / "constant" / "motion6DoF.dat",
                            {**ctx, "rows": self.motion_rows(job)})
        return case

    def prepare(self, job: CaseJob) -> Path:
        self.check_available()
        if job.unsteady and len(job.times) < 2:
            raise FoscError(f"case {job.name}: an unsteady run needs at least two time levels")
        self.settings(job)  # validate before any work
        root = job.case_dir
        init = root / "init"
        (init / "system").mkdir(parents=True, exist_ok=True)
        (init / "constant").mkdir(parents=True, exist_ok=True)
        # gmshToFoam needs a controlDict; render a first version without the patches
        render_template(self.template_dir, "system/controlDict.j2", init / "system" / "controlDict",
                        self.context(job, "init", {}))
        poly = init / "constant" / "polyMesh"
        if poly.exists():
            shutil.rmtree(poly)
        msh = Path(job.mesh.msh).resolve()
        _run(["gmshToFoam", str(msh)], init, root / "mesh.log")
        names = list(parse_boundary((poly / "boundary").read_text()))
        patches = self.patch_kinds(job, names)
        retype_patches(poly / "boundary", {n: ("patch" if k in ("farfield", "outflow") else k)
                                           for n, k in patches.items()})
        self.render_stage(job, "init", patches)
        if job.unsteady:
            motion = root / "motion"
            (motion / "constant").mkdir(parents=True, exist_ok=True)
            if (motion / "constant" / "polyMesh").exists():
                shutil.rmtree(motion / "constant" / "polyMesh")
            shutil.copytree(poly, motion / "constant" / "polyMesh")
            self.render_stage(job, "motion", patches)
        (root / "patches.txt").write_text("".join(f"{n} {k}\n" for n, k in patches.items()))
        return root

    # ---- run ----------------------------------------------------------------------------------
    def _patches(self, job: CaseJob) -> dict[str, str]:
        """Patch kinds written by prepare() (patches.txt)."""
        f = job.case_dir / "patches.txt"
        if not f.exists():
            raise FoscError(f"case {job.name}: {f} is missing", "run prepare() before launch()")
        return dict(line.split() for line in f.read_text().splitlines() if line.strip())

    def _clean(self, case: Path) -> None:
        for t, d in _time_dirs(case):
            if t > 0:
                shutil.rmtree(d)
        for d in [case / "postProcessing", *case.glob("processor*")]:
            if d.exists():
                shutil.rmtree(d)

    def _solve(self, job: CaseJob, case: Path, application: str, parser: _LogParser,
               decompose: bool = True) -> None:
        n = self.n_procs(job)
        log = job.case_dir / f"{case.name}.log"
        if n > 1:
            if decompose:
                _run(["decomposePar", "-force"], case, log)
            mpirun = ["mpirun", "--oversubscribe", "-np", str(n)]
            if hasattr(os, "geteuid") and os.geteuid() == 0:
                mpirun.insert(1, "--allow-run-as-root")
            cmd = [*mpirun, application, "-parallel"]
        else:
            cmd = [application]
        rc = stream_subprocess(cmd, case, log, parser, env=_env())
        if rc != 0:
            raise _Failed(rc, _tail(log))

    # ---- resume -------------------------------------------------------------------------------
    def _inputs_stamp(self, job: CaseJob, motion: Path) -> str:
        """Hash of everything the motion stage's result depends on (its case files and the settings)."""
        h = hashlib.sha256(self.settings(job).model_dump_json().encode())
        files = [motion / "system" / f for f in ("controlDict", "fvSchemes", "fvSolution", "decomposeParDict")]
        files += [motion / "constant" / f for f in ("thermophysicalProperties", "dynamicMeshDict")]
        table = motion / "constant" / "motion6DoF.dat"
        files += [table]
        files += [motion / "constant" / "polyMesh" / f for f in ("points", "faces", "owner", "neighbour", "boundary")]
        for f in files:
            h.update(f.name.encode())
            if f == table:
                # the motion at the time levels (the row beyond the end only guards the last sub-step)
                ctx = {**self.context(job, "motion", {}), "rows": self.motion_rows(job, beyond_end=False)}
                h.update(render_text(self.template_dir, "constant/motion6DoF.dat.j2", ctx).encode())
            elif f.exists():
                h.update(f.read_bytes())
        return h.hexdigest()

    def _checkpoint(self, job: CaseJob, motion: Path) -> float | None:
        """Latest complete checkpoint time of the motion stage (t > 0), or None; drops incomplete ones."""
        n = self.n_procs(job)
        roots = [motion / f"processor{i}" for i in range(n)] if n > 1 else [motion]
        if n > 1 and len(list(motion.glob("processor*"))) != n:
            return None

        def complete(d: Path) -> bool:
            need = [d / f for f in FIELDS]
            if (d / "polyMesh").exists():
                need.append(d / "polyMesh" / "points")
            return all(f.exists() and f.stat().st_size > 0 for f in need)

        times = sorted({t for r in roots for t, _ in _time_dirs(r) if t > 0}, reverse=True)
        for t in times:
            dirs = [d for r in roots for tt, d in _time_dirs(r) if tt == t]
            if len(dirs) == len(roots) and all(complete(d) for d in dirs):
                return t
            for d in dirs:  # written when the run was killed: latestTime must not pick it
                shutil.rmtree(d)
        return None

    def _resumable(self, job: CaseJob, motion: Path) -> float | None:
        stamp = motion / "fosc-inputs.sha256"
        if not stamp.exists() or stamp.read_text().strip() != self._inputs_stamp(job, motion):
            return None
        return self._checkpoint(job, motion)

    # ---- steady start from the bundled solver ---------------------------------------------------
    def _bundled_start(self, job: CaseJob, init: Path, progress: Progress | None) -> None:
        """Steady state of the bundled solver on the same mesh, written as init/0/{p,U,T}."""
        from dataclasses import replace

        from fosc.verification import cell_centroids, read_solution

        from .bundled import BundledAdapter

        bundled = BundledAdapter()
        # the same boundary conditions: the spec's, or the patch names (checked by patch_kinds)
        bcs = {n: job.boundary_conditions.get(n, n) for n in self._patches(job)}
        bjob = replace(job, name=f"{job.name}-bundled-start", mode="steady", case_dir=job.case_dir / "bundled-start",
                       times=np.zeros(0), solver_settings={}, processes=1, boundary_conditions=bcs)
        bundled.run(bjob, progress)
        sol = read_solution(bjob.case_dir)
        centres = cell_centroids(Path(job.mesh.su2))
        _run(["postProcess", "-func", "writeCellCentres", "-time", "0"], init, job.case_dir / "init.log")
        foam_centres = read_internal_field(init / "0" / "C")
        for f in init.joinpath("0").glob("C*"):
            f.unlink()
        if len(foam_centres) != len(sol):
            raise FoscError(f"case {job.name}: the OpenFOAM mesh has {len(foam_centres)} cells, the bundled "
                            f"solution {len(sol)}", "both must come from the same fosc mesh; re-run `fosc mesh`")
        from scipy.spatial import cKDTree

        dist, idx = cKDTree(centres).query(foam_centres)
        if dist.max() > 1e-6 * job.reference_length or len(np.unique(idx)) != len(idx):
            raise FoscError(f"case {job.name}: OpenFOAM cells do not match the bundled mesh's cells "
                            f"(largest centre distance {dist.max():.3g} m)",
                            "both must come from the same fosc mesh; re-run `fosc mesh`")
        rho, vel, p = sol[idx, 0], sol[idx, 1:4], sol[idx, 4]
        write_internal_field(init / "0" / "p", p)
        write_internal_field(init / "0" / "T", p / (rho * job.flow.gas_constant))
        write_internal_field(init / "0" / "U", vel)

    def launch(self, job: CaseJob, progress: Progress | None = None) -> RawHistory:
        version = self.check_available()
        s = self.settings(job)
        root = job.case_dir
        init, motion = root / "init", root / "motion"
        resume_from = self._resumable(job, motion) if job.unsteady else None
        if resume_from is None:
            raw = self._steady_start(job, s, version, progress)
            if not job.unsteady:
                return raw
            last_t, last = _time_dirs(init)[-1]
            if last_t <= 0:
                raise SolverError(f"case {job.name}: the steady start wrote no solution in {init}",
                                  "this is a bug in the adapter's controlDict; please report it", exit_code=3)
            self._clean(motion)
            for f in FIELDS:
                shutil.copy2(last / f, motion / "0" / f)
            write_atomic(motion / "fosc-inputs.sha256", self._inputs_stamp(job, motion) + "\n")
        else:
            with open(root / "motion.log", "a") as log:
                log.write(f"fosc: resuming the motion stage from its checkpoint at t = {resume_from:.9g} s\n")
        # --- stage 2: the forced oscillation, from the steady state (or the newest checkpoint)
        dt = job.dt
        total = len(job.times) - 1
        p_mot = _LogParser(total, lambda t: int(round(t / dt)), progress)
        try:
            self._solve(job, motion, self.context(job, "motion", {})["application"], p_mot,
                        decompose=resume_from is None)
        except _Failed as exc:
            raw = self._history(job, motion, p_mot.finish(), version, False, message=exc.message)
            raise SolverError(f"case {job.name}: OpenFOAM run failed: {exc.message}",
                              f"see {root / 'motion.log'}; the history so far was kept, and a new `fosc run` "
                              "resumes from the last checkpoint if the inputs are unchanged", exit_code=3
                              ).with_history(raw) from None
        raw = self._history(job, motion, p_mot.finish(), version, True)
        t = raw.data["time"].to_numpy()
        if len(t) == 0 or t[-1] < job.times[-1] - 1e-6 * job.dt:
            raw.complete, raw.message = False, "the run stopped before the last time level"
        return raw

    def _steady_start(self, job: CaseJob, s: OpenFOAMSettings, version: str,
                      progress: Progress | None) -> RawHistory:
        """Stage 1: the steady state in init/ (reconstructed); its history (the result of mode steady)."""
        root, init = job.case_dir, job.case_dir / "init"
        n = self.n_procs(job)
        init_ctx = self.context(job, "init", {})
        self._clean(init)
        if s.init_source == "bundled":
            self._bundled_start(job, init, progress if not job.unsteady else None)
        total_init = s.init_iterations if s.solver == "rhoPimpleFoam" else 0
        counter = {"i": 0}

        def init_step(_t: float) -> int:
            counter["i"] += 1
            return counter["i"]

        p_init = _LogParser(total_init, init_step, progress if not job.unsteady else None)
        central = s.solver == "rhoCentralDyMFoam"
        phases = self.init_phases(job) if central else [None]
        patches = self._patches(job)
        try:
            for i, _ in enumerate(phases):
                if central:  # re-render the run controls of this phase (prepare() rendered the last)
                    ctx = self.context(job, "init", patches, phase=i)
                    for name in ("system/controlDict", "system/fvSchemes"):
                        render_template(self.template_dir, name + ".j2", init / name, ctx)
                    if i > 0 and n > 1:
                        _run(["reconstructPar", "-latestTime", "-fields", "(" + " ".join(FIELDS) + ")"], init,
                             root / "init.log")
                self._solve(job, init, init_ctx["application"], p_init)
        except _Failed as exc:
            raw = self._history(job, init, p_init.finish(), version, False, steady=True, message=exc.message)
            raise SolverError(f"case {job.name}: steady start of OpenFOAM failed: {exc.message}",
                              f"see {root / 'init.log'}; lower init_max_co or raise init_iterations, or start "
                              "from the bundled solver (init_source = \"bundled\")",
                              exit_code=3).with_history(raw) from None
        if n > 1:
            _run(["reconstructPar", "-latestTime", "-fields", "(" + " ".join(FIELDS) + ")"], init,
                 root / "init.log")
        return self._history(job, init, p_init.finish(), version, True, steady=True)

    def _history(self, job: CaseJob, case: Path, log_rows: pd.DataFrame, version: str, complete: bool,
                 steady: bool = False, message: str = "") -> RawHistory:
        t, F, M = read_forces(case)
        coeffs = body_coefficients(job, t if not steady else np.zeros_like(t), F, M)
        if steady:
            coeffs["step"] = np.arange(1, len(t) + 1)
            coeffs["time"] = 0.0
            n = min(len(coeffs), len(log_rows))
            for c in ("inner_iters", "res_final"):
                coeffs[c] = np.nan
                if n:
                    coeffs.loc[: n - 1, c] = log_rows[c].to_numpy()[:n]
            coeffs["inner_iters"] = coeffs["inner_iters"].fillna(1)
            data = coeffs
        else:
            central = self.settings(job).solver == "rhoCentralDyMFoam"
            if central and len(t) > 1:
                # explicit sub-steps -> fosc's time levels: time average over [t_n - dt/2, t_n + dt/2]
                # (centred, so no phase shift; removes the sub-step ringing of the explicit scheme,
                # which point sampling would alias onto the levels)
                # OpenFOAM stops within half a sub-step of endTime: that level counts as reached
                tol = 0.51 * float(np.max(np.diff(t))) + 1e-9 * job.dt
                levels = job.times[1:][job.times[1:] <= t[-1] + tol]
                data = pd.DataFrame({"time": levels})
                for c in ("CA", "CY", "CN", "Cl", "Cm", "Cn"):
                    data[c] = _window_mean(coeffs["time"].to_numpy(), coeffs[c].to_numpy(), levels, job.dt)
                # explicit sub-steps in each level, from the force rows (one per sub-step; the log
                # of a resumed run lacks the part before the checkpoint)
                counts = np.searchsorted(t, levels + 1e-9 * job.dt, side="right")
                data["inner_iters"] = np.diff(np.concatenate([[0], counts]))
                data["res_final"] = np.nan
            else:
                data = coeffs
                if len(log_rows):
                    lr = log_rows.drop_duplicates("time", keep="last")
                    data = pd.merge_asof(data.sort_values("time"), lr[["time", "inner_iters", "res_final"]]
                                         .sort_values("time"), on="time", direction="nearest",
                                         tolerance=1e-9 * max(job.times[-1], 1e-30))
                else:
                    data["inner_iters"], data["res_final"] = np.nan, np.nan
            data["step"] = np.rint(data["time"].to_numpy() / job.dt).astype(int)
        cols = ["step", "time", "Cm", "CN", "CA", "CY", "Cl", "Cn", "res_final", "inner_iters"]
        return RawHistory(data[cols].reset_index(drop=True), version, complete, message)


def _window_mean(t: np.ndarray, y: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Time average (trapezoidal, linear between samples) of y(t) over [c - w/2, c + w/2] ∩ [t0, t1]."""
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])

    def integral(x):
        x = np.clip(x, t[0], t[-1])
        i = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
        yx = y[i] + (y[i + 1] - y[i]) * (x - t[i]) / np.where(t[i + 1] > t[i], t[i + 1] - t[i], 1.0)
        return cum[i] + 0.5 * (y[i] + yx) * (x - t[i])

    lo, hi = np.clip(centres - width / 2, t[0], t[-1]), np.clip(centres + width / 2, t[0], t[-1])
    out = (integral(hi) - integral(lo)) / np.where(hi > lo, hi - lo, 1.0)
    return np.where(hi > lo, out, np.interp(centres, t, y))


class _Failed(Exception):
    def __init__(self, rc: int, message: str):
        super().__init__(message)
        self.rc, self.message = rc, message or f"exit code {rc}"
