"""Helpers shared by the body modules: gmsh session, boundary classification, size fields."""
from __future__ import annotations

import contextlib
import ctypes
import signal

import gmsh

from ..names import BC_KINDS as MARKERS  # the physical groups are named after the boundary-condition kinds

# Room for one `struct sigaction` (152 bytes with glibc on x86-64 and aarch64): the dispositions
# are saved and put back as opaque bytes, so no C layout is written out here.
_SIGACTION_BYTES = 512


@contextlib.contextmanager
def _signal_dispositions_kept():
    """Put back every signal disposition of the process as it was before the block.

    gmsh.initialize resets SIGPIPE, SIGTERM, SIGHUP, SIGSEGV, SIGFPE, ... to SIG_DFL (seen with
    strace, gmsh 4.15), whatever the process had: SIGPIPE then no longer is the SIG_IGN Python
    starts with, and a write to a socket whose peer just died (the in-process Dask scheduler of
    a test session or of `--executor slurm`, sending to a SIGKILLed worker) kills the whole
    process with SIGPIPE instead of raising BrokenPipeError; faulthandler's SIGSEGV handler is
    gone as well. libc's sigaction, not the signal module: this runs in any thread, and Python's
    own handlers are put back as they were."""
    libc = ctypes.CDLL(None, use_errno=True)
    saved = {}
    for sig in range(1, signal.NSIG):
        old = ctypes.create_string_buffer(_SIGACTION_BYTES)
        if libc.sigaction(sig, None, old) == 0:
            saved[sig] = old
    try:
        yield
    finally:
        for sig, old in saved.items():
            libc.sigaction(sig, old, None)  # fails only for SIGKILL/SIGSTOP, which nobody changed


def initialize() -> None:
    """gmsh.initialize without signal handlers (so that it works from any thread), leaving the
    process's signal dispositions as they were."""
    with _signal_dispositions_kept():
        gmsh.initialize(readConfigFiles=False, interruptible=False)


@contextlib.contextmanager
def session(name: str, threads: int = 0):
    """A fresh gmsh model; initialises gmsh (initialize()) if needed and finalises it again if
    we initialised it."""
    owner = not gmsh.isInitialized()
    if owner:
        initialize()
    gmsh.model.add(name)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.Verbosity", 2)
        if threads:
            gmsh.option.setNumber("General.NumThreads", threads)
        gmsh.logger.start()
        yield gmsh
    finally:
        with contextlib.suppress(Exception):
            gmsh.logger.stop()
        with contextlib.suppress(Exception):
            gmsh.model.remove()
        if owner:
            gmsh.finalize()


def last_errors() -> str:
    with contextlib.suppress(Exception):
        msgs = [m for m in gmsh.logger.get() if "rror" in m]
        return "; ".join(msgs[-3:])
    return ""


def bbox(dim, tag):
    return gmsh.model.occ.getBoundingBox(dim, tag)


def classify(volume_tags, *, x_out: float, inside_body, tol: float) -> dict[str, list[int]]:
    """Split the boundary surfaces of the fluid volume(s) into the four markers.
    symmetry: planar at y = 0; outflow: planar at x = x_out; wall: bounding box inside the
    body box (callable inside_body(bbox) -> bool); farfield: the rest."""
    surfs = gmsh.model.getBoundary([(3, v) for v in volume_tags], combined=True, oriented=False)
    groups = {m: [] for m in MARKERS}
    for dim, tag in surfs:
        tag = abs(tag)
        x0, y0, z0, x1, y1, z1 = gmsh.model.getBoundingBox(2, tag)
        if abs(y0) < tol and abs(y1) < tol:
            groups["symmetry"].append(tag)
        elif abs(x0 - x_out) < tol and abs(x1 - x_out) < tol:
            groups["outflow"].append(tag)
        elif inside_body((x0, y0, z0, x1, y1, z1)):
            groups["wall"].append(tag)
        else:
            groups["farfield"].append(tag)
    return groups


def add_groups(volume_tags, groups: dict[str, list[int]]) -> None:
    gmsh.model.addPhysicalGroup(3, list(volume_tags), name="fluid")
    for name in MARKERS:
        if not groups[name]:
            raise RuntimeError(f"no surfaces found for marker {name!r}")
        gmsh.model.addPhysicalGroup(2, sorted(groups[name]), name=name)


def threshold_field(entities: dict, size_min: float, size_max: float, dist_min: float,
                    growth: float, sampling: int = 0) -> int:
    """Distance + Threshold: size_min up to dist_min, then growing linearly with slope
    `growth` (size per unit distance) to size_max."""
    fd = gmsh.model.mesh.field.add("Distance")
    for key, val in entities.items():
        gmsh.model.mesh.field.setNumbers(fd, key, list(val))
    if sampling:
        gmsh.model.mesh.field.setNumber(fd, "Sampling", sampling)
    ft = gmsh.model.mesh.field.add("Threshold")
    gmsh.model.mesh.field.setNumber(ft, "InField", fd)
    gmsh.model.mesh.field.setNumber(ft, "SizeMin", size_min)
    gmsh.model.mesh.field.setNumber(ft, "SizeMax", size_max)
    gmsh.model.mesh.field.setNumber(ft, "DistMin", dist_min)
    gmsh.model.mesh.field.setNumber(ft, "DistMax", dist_min + max(size_max - size_min, 0.0) / growth)
    return ft


def constant_field(surfaces: list[int], size: float) -> int:
    """Exactly `size` on the given surfaces (and their boundary curves), +inf elsewhere."""
    fc = gmsh.model.mesh.field.add("Constant")
    gmsh.model.mesh.field.setNumbers(fc, "SurfacesList", list(surfaces))
    gmsh.model.mesh.field.setNumber(fc, "VIn", size)
    gmsh.model.mesh.field.setNumber(fc, "VOut", 1e22)
    gmsh.model.mesh.field.setNumber(fc, "IncludeBoundary", 1)
    return fc


def min_field(fields: list[int]) -> None:
    fm = gmsh.model.mesh.field.add("Min")
    gmsh.model.mesh.field.setNumbers(fm, "FieldsList", fields)
    gmsh.model.mesh.field.setAsBackgroundMesh(fm)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)


def generate_3d(fields: list[int], size_max: float, size_min: float) -> None:
    """Tetrahedra sized by the smallest of the fields: Frontal-Delaunay surfaces, Delaunay volume."""
    min_field(fields)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size_max)
    gmsh.option.setNumber("Mesh.MeshSizeMin", size_min)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)
    gmsh.model.mesh.generate(3)
