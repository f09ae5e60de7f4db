"""RANS meshes: prism layers on the walls (gmsh boundary-layer extrusion), tetrahedra outside.

Choice (3-D bodies): the wall surfaces are meshed with triangles and extruded along the mesh
normals by ``gmsh.model.geo.extrudeBoundaryLayer`` (one prism per layer, heights from
fosc.mesh.boundary_layer); the tetrahedral region lies between the top of the layers and the
outer boundary, built in gmsh's built-in kernel. gmsh's BoundaryLayer *field* is 2-D only, so
it is used for the plate (a 2-D mesh extruded one cell in y), where it also fans the layers
round the sharp leading and trailing edges.

What fails, and what follows from it:
- The extrusion directions are ours by default (fosc.mesh.layer_normals: angle-weighted node
  normals, the stack thinned at creases); gmsh's own (``normals = "gmsh"``) lean onto the
  finer-meshed face at corners and twist the prisms there.
- gmsh's extrusion takes the averaged mesh normal at every node, also at nodes on the edge of
  the extruded surfaces; on the half models of the Euler meshes the layers then leave the
  symmetry plane y = 0 (and the cone's base plane), so the lateral faces are not planar and the
  symmetry plane cannot be closed. The RANS ANF is therefore a **full 360 deg model**
  (symmetry factor 1, about twice the cells of a half model): its wall is a closed surface with
  no edge. The cone (base on the outflow plane) is not built yet for the same reason.
- Degenerate curves (the poles of revolved surfaces) are skipped by the extrusion and leave
  holes in the top of the layers; the body is built from OCC primitives (sphere, cone,
  cylinder) whose poles are inside the body, and split by the planes y = 0 and z = 0 into
  patches without seams.
- At convex edges (fin tips, the base rim, square fin edges) the layers are sheared along the
  averaged normal (no fan); at the concave fin-body junction they converge. The total layer
  thickness must stay well below the fin thickness and the surface cell size (checked here).
"""
from __future__ import annotations

import math

from . import anf, boundary_layer, layer_normals

SYMMETRY_FACTOR = {"anf": 1.0, "plate": 1.0, "flatplate": 1.0}
BODIES = tuple(SYMMETRY_FACTOR)
#: bodies meshed with a boundary-layer grid only (no Euler mesh)
RANS_ONLY = ("flatplate",)
#: [mesh.boundary_layer] keys a body's grid does not use (its wall-normal points come from the level)
UNUSED_LAYER_KEYS = {"flatplate": ("growth", "layers", "normals", "edge_scale"),
                     "plate": ("normals", "edge_scale")}


def body_length(body: str, p) -> float:
    """The x of the skin-friction estimate by default [m]."""
    return {"anf": lambda: p.length * p.d, "plate": lambda: p.chord,
            "flatplate": lambda: p.plate_length}[body]()


def for_level(body: str, p, level: str, bl: dict) -> dict:
    """The layer record of mesh.json at ``level``: ``bl`` itself for the prism-layer meshes,
    the structured grid's wall-normal parameters for the flat plate (ValueError if they do not fit)."""
    if body == "flatplate":
        from . import flatplate
        return flatplate.layers(p, level, bl)
    return bl


def build(body: str, p, level: str, bl: dict) -> None:
    """Mesh ``body`` (its Params ``p``) at ``level`` with the layers ``bl`` (a
    boundary_layer.resolve() dict) in the current gmsh model."""
    if body == "anf":
        _anf(p, level, bl)
    elif body == "plate":
        from . import plate
        plate.build(p, level, boundary_layer=bl)
    elif body == "flatplate":
        from . import flatplate
        flatplate.build(p, level, bl)
    else:
        raise ValueError(f"no RANS mesh for body {body!r} yet (RANS meshes: {', '.join(BODIES)})")


def layer_limit(body: str, p, level: str) -> float:
    """The thickest layer stack [m] the body's smallest wall features allow at ``level`` (inf: no
    limit): layers thicker than about half the fin-edge cells fold over at the concave fin-body
    junction (the nodes there move along the averaged normal, their neighbours normal to the
    fin or to the body)."""
    if body != "anf":
        return math.inf
    f = anf.LEVEL_FACTOR[level]
    h_fin = min(p.size_fin_edge * f, p.size_wall * f) * p.d
    return 0.5 * min(p.fin_thickness * p.d, h_fin)


def fit_layers(body: str, p, level: str, bl: dict) -> int:
    """The most layers (at most boundary_layer.MAX_LAYERS, at least 0) of ``bl``'s first cell and
    growth whose stack stays within layer_limit at ``level``."""
    limit = layer_limit(body, p, level)
    heights = boundary_layer.layer_heights(bl["first_cell_height"], bl["growth"], boundary_layer.MAX_LAYERS)
    return int((heights <= limit).sum())


def check_layers(body: str, p, level: str, bl: dict) -> None:
    """ValueError if the layers are too thick for the body's smallest features at ``level``
    (layer_limit)."""
    limit = layer_limit(body, p, level)
    total = bl["total_thickness"]
    if total > limit:
        fit = fit_layers(body, p, level, bl)
        raise ValueError(f"boundary layer {total:.3g} m thick, more than half the fin thickness "
                         f"or the fin-edge cell size at level {level} ({limit:.3g} m); use fewer "
                         f"layers ({fit} fit with this growth and first cell, or layers = \"fit\"), "
                         "a smaller growth or a smaller y_plus")


def _anf_walls(p: anf.Params) -> list[int]:
    """The closed ANF wall (whole body) as OCC surfaces without seams or poles; returns their
    tags (the solid itself is removed, the surfaces stay)."""
    import gmsh

    occ = gmsh.model.occ
    d = p.d
    th = math.radians(p.nose_half_angle_deg)
    rt, L = p.tip_radius, p.length
    xc = rt / math.sin(th)
    xt, zt = xc - rt * math.sin(th), rt * math.cos(th)
    xs = 0.5 / math.tan(th)
    # the sphere's poles (on its z axis) lie inside the cone, so the wall has no degenerate curve
    parts = [(3, occ.addSphere(xc * d, 0, 0, rt * d)),
             (3, occ.addCone(xt * d, 0, 0, (xs - xt) * d, 0, 0, zt * d, 0.5 * d)),
             (3, occ.addCylinder(xs * d, 0, 0, (L - xs) * d, 0, 0, 0.5 * d))]
    r0 = 0.25
    for k in range(4):
        phi = math.radians(p.fin_roll_deg + 90.0 * k)
        if p.fin_le_bevel_deg == 0 and p.fin_te_bevel_deg == 0:
            b = occ.addBox((L - p.fin_chord) * d, -p.fin_thickness / 2 * d, r0 * d,
                           p.fin_chord * d, p.fin_thickness * d, (0.5 + p.fin_span - r0) * d)
        else:
            b = anf._fin_prism(occ, p, r0)
        occ.rotate([(3, b)], 0, 0, 0, 1, 0, 0, phi - math.pi / 2)
        parts.append((3, b))
    body, _ = occ.fuse(parts[:1], parts[1:])
    # split the periodic surfaces (cone, cylinder) at y = 0 and z = 0: no seams
    big = 4 * (L + 1) * d
    py = occ.addRectangle(-big, -big, 0, 2 * big, 2 * big)
    occ.rotate([(2, py)], 0, 0, 0, 1, 0, 0, math.pi / 2)
    pz = occ.addRectangle(-big, -big, 0, 2 * big, 2 * big)
    pieces, _ = occ.fragment(body, [(2, py), (2, pz)])
    occ.synchronize()
    vols = [t for dim, t in pieces if dim == 3]
    walls = sorted({abs(t) for _, t in gmsh.model.getBoundary([(3, v) for v in vols],
                                                              combined=True, oriented=False)})
    occ.remove([(3, v) for v in vols])
    occ.remove([e for e in occ.getEntities(2) if e[1] not in walls], recursive=True)
    occ.synchronize()
    return walls


def _outer_cylinder(x_in: float, x_out: float, radius: float, size: float):
    """Inflow disk, outflow disk and the lateral surface (four patches) of the far-field
    cylinder about the x axis, in the built-in kernel; returns (inflow, outflow, lateral)."""
    import gmsh

    geo = gmsh.model.geo

    def ring(x):
        c = geo.addPoint(x, 0, 0, size)
        ps = [geo.addPoint(x, radius * math.cos(a), radius * math.sin(a), size)
              for a in (0, math.pi / 2, math.pi, 1.5 * math.pi)]
        return ps, [geo.addCircleArc(ps[k], c, ps[(k + 1) % 4]) for k in range(4)]

    pin, ain = ring(x_in)
    pout, aout = ring(x_out)
    axial = [geo.addLine(pin[k], pout[k]) for k in range(4)]
    inflow = geo.addPlaneSurface([geo.addCurveLoop(ain)])
    outflow = geo.addPlaneSurface([geo.addCurveLoop(aout)])
    lateral = [geo.addSurfaceFilling([geo.addCurveLoop([ain[k], axial[(k + 1) % 4], -aout[k],
                                                        -axial[k]])]) for k in range(4)]
    return inflow, outflow, lateral


def _anf(p: anf.Params, level: str, bl: dict) -> None:
    import gmsh  # here, not on import, like the body modules

    from . import _gmsh

    d = p.d
    f = anf.LEVEL_FACTOR[level]
    h_wall = p.size_wall * f * d
    h_fin = min(p.size_fin_edge * f, p.size_wall * f) * d
    h_tip = min(p.size_tip * f, p.size_wall * f) * d
    R = p.farfield_radius
    h_far = min(p.size_far * f, R / 3) * d
    g = min(p.growth * f, 0.6)
    check_layers("anf", p, level, bl)

    walls = _anf_walls(p)
    tol = 1e-4 * d
    fin_x0 = (p.length - p.fin_chord) * d - tol
    wall_curves = {abs(c) for s in walls
                   for _, c in gmsh.model.getBoundary([(2, s)], combined=False, oriented=False)}
    fin_curves = [c for c in wall_curves if gmsh.model.getBoundingBox(1, c)[0] > fin_x0]
    th = math.radians(p.nose_half_angle_deg)
    xa = p.tip_radius / math.sin(th) - p.tip_radius
    tip = gmsh.model.occ.addPoint(xa * d, 0, 0)  # size-field seed only (not in the mesh)
    gmsh.model.occ.synchronize()
    fields = [
        _gmsh.threshold_field({"PointsList": [tip]}, h_tip, h_far, 0.0, g),
        _gmsh.threshold_field({"CurvesList": fin_curves}, h_fin, h_far, 0.0, g, sampling=60),
        _gmsh.threshold_field({"SurfacesList": walls}, h_wall, h_far, 0.0, g, sampling=40),
        _gmsh.constant_field(walls, h_wall),
    ]
    _gmsh.min_field(fields)
    gmsh.option.setNumber("Mesh.MeshSizeMax", h_far)
    gmsh.option.setNumber("Mesh.MeshSizeMin", h_tip * 0.5)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.option.setNumber("Mesh.Algorithm3D", 1)

    heights = boundary_layer.layer_heights(bl["first_cell_height"], bl["growth"], bl["layers"])
    gmsh.option.setNumber("Geometry.ExtrudeReturnLateralEntities", 0)
    inputs = bl["inputs"]
    view = -1  # gmsh's own normals
    if inputs["normals"] == "angle_weighted":
        view = layer_normals.extrusion_view(walls, inputs["edge_scale"], h_fin)
    out = gmsh.model.geo.extrudeBoundaryLayer([(2, s) for s in walls], [1] * len(heights),
                                              [float(h) for h in heights], True, False, view)
    tops = [out[i - 1][1] for i in range(1, len(out)) if out[i][0] == 3]
    layer_vols = [t for dim, t in out if dim == 3]
    inflow, outflow, lateral = _outer_cylinder(-p.upstream * d, (p.length + p.downstream) * d,
                                               R * d, h_far)
    geo = gmsh.model.geo
    outer = geo.addSurfaceLoop([inflow, outflow] + lateral)
    inner = geo.addSurfaceLoop(tops)
    vol = geo.addVolume([outer, inner])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(3, layer_vols + [vol], name="fluid")
    gmsh.model.addPhysicalGroup(2, walls, name="wall")
    gmsh.model.addPhysicalGroup(2, [inflow] + lateral, name="farfield")
    gmsh.model.addPhysicalGroup(2, [outflow], name="outflow")
    gmsh.model.mesh.generate(3)
