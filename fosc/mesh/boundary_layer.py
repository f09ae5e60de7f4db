"""Boundary-layer (RANS) mesh parameters: first-cell height from a target y+, layer heights.

A RANS mesh (``[mesh] kind = "rans"``) has prism layers on the walls and tetrahedra outside.
The first-cell height comes from the target y+ and the flat-plate skin friction at the
Reynolds number of the body length (or ``reynolds_length``):

    cf(Re_x) = (2 log10(Re_x) - 0.65)^-2.3          Schlichting's turbulent flat-plate fit
    u_tau = V sqrt(cf / 2),  y1 = y+ nu / u_tau = y+ / (Re_unit sqrt(cf / 2))

(H. Schlichting, Boundary-Layer Theory, the local skin-friction formula for the turbulent
smooth flat plate, valid for Re_x < 1e9; the usual one in y+ estimators). It is an estimate:
the y+ a RANS solution gives on the mesh differs where the flow is not a flat plate (the nose,
the fin leading edges, the base), and ``first_cell_height`` sets the height directly.
"""
from __future__ import annotations

import math
from typing import Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..flow import reynolds_per_m, sutherland_viscosity  # noqa: F401 - the one viscosity law, re-exported

CORRELATION = "Schlichting turbulent flat plate: cf = (2 log10(Re_x) - 0.65)^-2.3"
#: regime = "laminar" (a laminar verification plate): Blasius, cf = 0.664 / sqrt(Re_x) (F. M. White,
#: Viscous Fluid Flow, the flat-plate similarity solution; fosc.verification solves it)
LAMINAR_CORRELATION = "Blasius laminar flat plate: cf = 0.664 / sqrt(Re_x)"
BLASIUS_CF_SQRT_RE = 0.664


#: most prism layers a stack may have (also the search range of layers = "fit")
MAX_LAYERS = 100


class BoundaryLayer(BaseModel):
    """[mesh.boundary_layer] plus the flow's unit Reynolds number (the study passes it)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    y_plus: float = Field(1.0, gt=0, le=500, description="target y+ of the first layer's "
                          "height (the first cell centre sits at about half of it)")
    growth: float = Field(1.2, ge=1.0, le=2.0, description="height ratio of successive layers")
    layers: Union[Literal["fit"], int] = Field(15, description="number of prism layers (1 to MAX_LAYERS), or "
                                               "\"fit\": the most whose stack fits the level's smallest wall "
                                               "features (fosc.mesh.rans.check_layers), so that one spec meshes at "
                                               "every level")
    first_cell_height: Optional[float] = Field(None, gt=0, description="[m]; set, it overrides "
                                               "y_plus")
    reynolds_length: Optional[float] = Field(None, gt=0, description="x of the cf estimate [m] "
                                             "(default: the body length)")
    normals: Literal["angle_weighted", "gmsh"] = Field("angle_weighted", description="extrusion "
                                                       "directions of the prism layers (3-D bodies): "
                                                       "our angle-weighted node normals thinned at "
                                                       "creases (fosc.mesh.layer_normals), or gmsh's "
                                                       "own (per-triangle mean, no thinning)")
    edge_scale: float = Field(0.3, gt=0, le=1, description="layer stack height at the walls' creases "
                              "(fin edges and corners, fin roots, base rim) over the nominal, rising "
                              "to 1 over the fin-edge cell size (normals = angle_weighted)")
    regime: Literal["turbulent", "laminar"] = Field("turbulent", description="which flat-plate skin "
                                                   "friction the y+ estimate uses")
    reynolds_per_m: float = Field(..., gt=0, description="rho V / mu of the free stream [1/m]")

    @field_validator("layers")
    @classmethod
    def _layer_count(cls, v):
        if v != "fit" and not 1 <= v <= MAX_LAYERS:
            raise ValueError(f"must be 1 to {MAX_LAYERS} or \"fit\"")
        return v


def skin_friction(re_x: float) -> float:
    """Local turbulent flat-plate skin-friction coefficient (see the module doc)."""
    if re_x <= 1.0:
        raise ValueError(f"Reynolds number {re_x:g} too small for a turbulent estimate")
    return (2.0 * math.log10(re_x) - 0.65) ** -2.3


def laminar_skin_friction(re_x: float) -> float:
    """Local laminar flat-plate skin-friction coefficient, Blasius."""
    return BLASIUS_CF_SQRT_RE / math.sqrt(re_x)


def first_cell_height(y_plus: float, reynolds_per_m: float, x: float, regime: str = "turbulent") -> float:
    """Wall-normal height [m] of the first cell for ``y_plus`` at distance ``x`` [m]."""
    cf = (laminar_skin_friction if regime == "laminar" else skin_friction)(reynolds_per_m * x)
    return y_plus / (reynolds_per_m * math.sqrt(0.5 * cf))


def layer_heights(h1: float, growth: float, layers: int) -> "np.ndarray":
    """Cumulative heights of the layer tops [m]: h1, h1 (1 + g), ..."""
    import numpy as np  # here, not at the top: checking a spec (fosc.spec imports this) needs no numpy

    return np.cumsum(h1 * growth ** np.arange(layers))


def resolve(bl: BoundaryLayer, body_length: float, layers: int | None = None) -> dict:
    """The layer parameters and the y+ estimate, as recorded in mesh.json; `layers` the count
    when the spec says "fit" (fosc.mesh.rans.fit_layers), MAX_LAYERS until it is known."""
    x = bl.reynolds_length or body_length
    re_x = bl.reynolds_per_m * x
    laminar = bl.regime == "laminar"
    cf = laminar_skin_friction(re_x) if laminar else skin_friction(re_x)
    h1 = bl.first_cell_height or first_cell_height(bl.y_plus, bl.reynolds_per_m, x, bl.regime)
    n = layers if layers is not None else (MAX_LAYERS if bl.layers == "fit" else bl.layers)
    heights = layer_heights(h1, bl.growth, n)
    inputs = bl.model_dump()
    if not laminar:  # the inputs are the mesh's hash: a turbulent mesh hashes as before `regime` existed
        inputs.pop("regime")
    return {
        "inputs": inputs,
        "correlation": LAMINAR_CORRELATION if laminar else CORRELATION,
        "reynolds_length": x, "reynolds_x": re_x, "cf": cf,
        "first_cell_height": h1,
        "y_plus_estimate": h1 * bl.reynolds_per_m * math.sqrt(0.5 * cf),
        "growth": bl.growth, "layers": n,
        "total_thickness": float(heights[-1]),
        "last_layer_height": float(h1 * bl.growth ** (n - 1)),
    }
