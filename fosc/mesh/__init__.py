"""Mesh stage: body geometry -> gmsh -> study/meshes/<body>-<level>-<hash12>/.

Entry point::

    result = build_mesh(body, params, level, study_dir, progress=None, force=False)

``params`` is a plain dict of the body's geometry/domain/size parameters (see
``fosc.mesh.<body>.Params`` for names and defaults; unknown keys raise ValueError). The mesh
directory holds ``mesh.msh`` (gmsh 4.1 ASCII, physical groups only: volume ``fluid``, surfaces
``wall``, ``symmetry``, ``farfield``, ``outflow``), ``mesh.su2`` (SU2 ASCII, same marker names)
and ``mesh.json`` (inputs, hash, statistics). A finished directory is reused unless
``force``. ``progress`` is an optional callable taking one str (status lines).

``boundary_layer`` (a dict for fosc.mesh.boundary_layer.BoundaryLayer, with the flow's
``reynolds_per_m``) asks for a RANS mesh: prism layers on the walls, tetrahedra outside
(fosc.mesh.rans; the RANS ANF is a full 360 deg model without ``symmetry`` marker). mesh.json
then has ``kind = "rans"`` and the layer parameters and y+ estimate under ``boundary_layer``.
The ``flatplate`` body is a structured boundary-layer grid only (fosc.mesh.flatplate).
"""
from __future__ import annotations

import json
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from ..errors import BAD_INPUT, SOLVER_FAILED, FoscError
from ..names import BODY_KINDS as BODIES
from ..names import MESH_LEVELS as LEVELS
from . import anf, cache, cone, flatplate, plate, rans
from . import boundary_layer as bl_model
from .cache import MESH_MODULE_VERSION

_MODULES = {"anf": anf, "plate": plate, "cone": cone, "flatplate": flatplate}

__all__ = ["BODIES", "LEVELS", "MeshResult", "MeshError", "MeshInputError", "build_mesh",
           "resolve_params", "default_params", "MESH_MODULE_VERSION"]


class MeshInputError(FoscError, ValueError):
    """Bad body, level or mesh parameter (a ValueError; the CLI shows message and hint)."""

    def __init__(self, message: str, hint: str = ""):
        super().__init__(message, hint, BAD_INPUT)


class MeshError(FoscError, RuntimeError):
    """gmsh failed or produced an unusable mesh."""

    def __init__(self, message: str, hint: str = ""):
        super().__init__(message, hint, SOLVER_FAILED)


@dataclass
class MeshResult:
    directory: Path
    su2: Path
    msh: Path
    hash: str
    n_cells: int
    stats: dict
    markers: list[str]
    symmetry_factor: float
    span: Optional[float]  # 2-D one-cell-thick meshes: thickness in y [m]; None for 3-D
    body: str = ""
    level: str = ""
    params: dict = field(default_factory=dict)
    cached: bool = False


def _module(body: str):
    if body not in _MODULES:
        raise MeshInputError(f"unknown body {body!r}", f"choose one of {', '.join(BODIES)}")
    return _MODULES[body]


def default_params(body: str) -> dict:
    return _module(body).Params().model_dump()


def resolve_params(body: str, params: dict | None):
    """Validate ``params`` against the body's parameter model (defaults filled in)."""
    mod = _module(body)
    params = dict(params or {})
    known = mod.Params.model_fields
    for key in params:
        if key not in known:
            raise MeshInputError(f"unknown {body} mesh parameter {key!r}",
                                 f"known parameters: {', '.join(known)}")
    try:
        return mod.Params(**params)
    except Exception as exc:  # pydantic ValidationError; keep its message (names the field)
        errs = getattr(exc, "errors", None)
        if callable(errs):
            text = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in errs())
        else:
            text = str(exc)
        raise MeshInputError(f"invalid {body} mesh parameters: {text}",
                             f"see fosc.mesh.{body}.Params for ranges and defaults") from exc


def _gmsh_version() -> str:
    import gmsh
    return gmsh.__version__


def _result(directory: Path, meta: dict, cached: bool) -> MeshResult:
    return MeshResult(
        directory=directory, su2=directory / "mesh.su2", msh=directory / "mesh.msh",
        hash=meta["hash"], n_cells=meta["stats"]["n_cells"], stats=meta["stats"],
        markers=list(meta["stats"]["boundaries"]), symmetry_factor=meta["symmetry_factor"],
        span=meta["span"], body=meta["body"], level=meta["level"], params=meta["params"],
        cached=cached)


def resolve_boundary_layer(body: str, p, bl: dict | None, level: str) -> dict | None:
    """The RANS layer parameters at ``level`` (boundary_layer.resolve; layers = "fit" resolved to
    the count rans.fit_layers allows there) or None for an Euler mesh."""
    if bl is None:
        if body in rans.RANS_ONLY:
            raise MeshInputError(f"body {body!r} has a boundary-layer grid only",
                                 'set [mesh] kind = "rans" and y_plus or first_cell_height in '
                                 "[mesh.boundary_layer]")
        return None
    if body not in rans.BODIES:
        raise MeshInputError(f"no RANS (boundary-layer) mesh for body {body!r} yet",
                             f"RANS meshes exist for {', '.join(rans.BODIES)}; use kind = \"euler\"")
    unused = sorted(set(bl) & set(rans.UNUSED_LAYER_KEYS.get(body, ())))
    if unused:
        raise MeshInputError(f"[mesh.boundary_layer] {', '.join(unused)}: not used by the {body} grid "
                             "(its wall-normal points come from the level)",
                             "give y_plus or first_cell_height (and reynolds_length) only")
    try:
        model = bl_model.BoundaryLayer(**bl)
    except Exception as exc:  # pydantic ValidationError: name the fields
        errs = getattr(exc, "errors", None)
        text = ("; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in errs())
                if callable(errs) else str(exc))
        raise MeshInputError(f"invalid boundary layer parameters: {text}",
                             "see fosc.mesh.boundary_layer.BoundaryLayer") from exc
    resolved = bl_model.resolve(model, rans.body_length(body, p))
    if model.layers == "fit":
        if rans.layer_limit(body, p, level) == math.inf:
            raise MeshInputError(f"[mesh.boundary_layer] layers = \"fit\": the {body} mesh has no "
                                 "feature the stack must fit", "give the number of layers")
        n = rans.fit_layers(body, p, level, resolved)
        if n < 1:
            raise MeshInputError(f"[mesh.boundary_layer] layers = \"fit\": not even one layer of "
                                 f"{resolved['first_cell_height']:.3g} m fits at level {level}",
                                 "use a smaller y_plus or first_cell_height")
        resolved = bl_model.resolve(model, rans.body_length(body, p), layers=n)
    return resolved


def build_mesh(body: str, params: dict | None, level: str, study_dir: Path, *,
               progress: Callable[[str], None] | None = None, force: bool = False,
               boundary_layer: dict | None = None) -> MeshResult:
    mod = _module(body)
    if level not in LEVELS:
        raise MeshInputError(f"unknown mesh level {level!r}", f"choose one of {', '.join(LEVELS)}")
    p = resolve_params(body, params)
    resolved = p.model_dump()
    bl = resolve_boundary_layer(body, p, boundary_layer, level)
    if bl is not None:
        try:
            rans.check_layers(body, p, level, bl)
        except ValueError as exc:
            raise MeshInputError(str(exc), "change [mesh.boundary_layer]") from None
        try:
            bl = rans.for_level(body, p, level, bl)
        except ValueError as exc:
            raise MeshInputError(f"{body} ({level}): {exc}",
                                 "change [mesh.boundary_layer] or the level") from None
    gv = _gmsh_version()
    h = cache.mesh_hash(body, resolved, level, gv, boundary_layer=bl and bl["inputs"])
    final = cache.cache_dir(Path(study_dir), body, level, h)
    say = progress or (lambda msg: None)
    meta_path = final / "mesh.json"
    if meta_path.exists() and not force:
        meta = json.loads(meta_path.read_text())
        say(f"mesh {final.name}: cached, {meta['stats']['n_cells']} cells")
        return _result(final, meta, cached=True)

    import gmsh

    from . import _gmsh, quality, su2

    say(f"meshing {body} ({level}) -> {final}")
    tmp = cache.make_temp_dir(final)
    t0 = time.perf_counter()
    try:
        with _gmsh.session(f"fosc-{body}-{level}"):
            try:
                if bl is None:
                    mod.build(p, level)
                else:
                    rans.build(body, p, level, bl)
            except Exception as exc:
                raise MeshError(f"gmsh failed meshing {body} ({level}): {exc} "
                                f"{_gmsh.last_errors()}".strip(),
                                "try another level or change the size parameters") from exc
            t_mesh = time.perf_counter() - t0
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            gmsh.option.setNumber("Mesh.Binary", 0)
            gmsh.option.setNumber("Mesh.SaveAll", 0)
            gmsh.write(str(tmp / "mesh.msh"))
            data = su2.collect(gmsh)
            su2.write_su2(tmp / "mesh.su2", data)
            st = quality.stats(gmsh, data)
            if bl is not None:
                bl = {**bl, "measured": quality.first_cell_heights(data, "wall")}
        if st["min_volume"] <= 0:
            raise MeshError(f"{body} ({level}) mesh has non-positive cell volumes "
                            f"(min {st['min_volume']:.3e})", "change the size parameters")
        st["mesh_time_s"] = round(t_mesh, 3)
        st["wall_time_s"] = round(time.perf_counter() - t0, 3)
        meta = {
            "body": body, "level": level, "params": resolved, "hash": h,
            "mesh_module_version": MESH_MODULE_VERSION, "gmsh_version": gv,
            "kind": "euler" if bl is None else "rans",
            "symmetry_factor": mod.SYMMETRY_FACTOR if bl is None else rans.SYMMETRY_FACTOR[body],
            "span": mod.span(p),
            "reference": mod.reference(p), "units": "m",
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "stats": st,
        }
        if bl is not None:
            meta["boundary_layer"] = bl
        (tmp / "mesh.json").write_text(json.dumps(meta, indent=2) + "\n")
        cache.publish(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    say(f"mesh {final.name}: {quality.summary(st)}; {st['wall_time_s']:.1f} s")
    return _result(final, meta, cached=False)
