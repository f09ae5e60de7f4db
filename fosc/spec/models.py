"""The case-spec models: every table of a case spec, resolved into SI quantities.

Every table and every model forbids unknown keys, so a typo is reported by its name instead of
being silently ignored. See `cases/anf.toml` for a commented example of every key.
"""
from __future__ import annotations

import json
import math
from typing import Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from fosc.adapter import DEFAULT_SOLVER
from fosc.errors import FoscError
from fosc.flow import GAMMA_AIR, GAS_CONSTANT_AIR, FlowState, sutherland_viscosity
from fosc.names import (BC_KINDS, BODY_KINDS, FLOW_MODELS, MESH_LEVELS, METHODS, MODES, OSCILLATING_MODES,
                        STEADY_ONLY_BODIES)

from .cluster import ClusterSpec

#: marker name -> boundary condition when [solver.boundary_conditions] does not name it: the
#: mesh helper names its markers after the kinds (a solver adapter may override one:
#: SolverAdapter.default_boundary_conditions)
DEFAULT_BCS = {kind: kind for kind in BC_KINDS}
VELOCITY_TOLERANCE = 0.005  # relative; [flow] velocity must match the derived speed


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=False)


class BodySpec(_Strict):
    """[body]: which geometry; `params` go unchanged to fosc.mesh.build_mesh (it checks them)."""

    kind: Literal[BODY_KINDS]  # type: ignore[valid-type]
    params: dict[str, Any] = Field(default_factory=dict)


class FlowSpec(_Strict):
    """[flow]: Mach number plus either static (pressure, temperature), total (total_pressure,
    total_temperature) or (reynolds_per_m, temperature) conditions of the free stream, SI units;
    `model` is what the solver solves (fosc.names.FLOW_MODELS)."""

    mach: float = Field(gt=0, le=10)
    pressure: float | None = Field(None, gt=0, description="static pressure p [Pa]")
    temperature: float | None = Field(None, gt=0, description="static temperature T [K]")
    total_pressure: float | None = Field(None, gt=0, description="total pressure P0 [Pa]")
    total_temperature: float | None = Field(None, gt=0, description="total temperature T0 [K]")
    gamma: float = Field(GAMMA_AIR, gt=1, le=5.0 / 3.0)
    gas_constant: float = Field(GAS_CONSTANT_AIR, gt=0)
    velocity: float | None = Field(None, gt=0, description="optional check of the derived speed [m/s]")
    reynolds_per_m: float | None = Field(None, gt=0, description="unit Reynolds number rho V / mu [1/m] "
                                         "(Sutherland's mu(T)), instead of pressure")
    model: Literal[FLOW_MODELS] = "euler"  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _one_condition(self) -> "FlowSpec":
        if self.reynolds_per_m is not None:
            if self.temperature is None or self.pressure is not None or self.total_pressure is not None \
                    or self.total_temperature is not None:
                raise ValueError("reynolds_per_m goes with temperature only (it sets the pressure): "
                                 "drop pressure / total_pressure / total_temperature")
            return self
        static = (self.pressure is not None, self.temperature is not None)
        total = (self.total_pressure is not None, self.total_temperature is not None)
        if all(static) == all(total) or any(static) != all(static) or any(total) != all(total):
            raise ValueError("give either pressure and temperature (static) or total_pressure and "
                             "total_temperature (stagnation), not both and not one of a pair")
        return self

    def state(self) -> FlowState:
        """The resolved free stream."""
        g, R, M = self.gamma, self.gas_constant, self.mach
        if self.total_temperature is not None:
            ratio = 1.0 + 0.5 * (g - 1.0) * M * M
            T = self.total_temperature / ratio
            p = self.total_pressure * ratio ** (-g / (g - 1.0))
        else:
            T, p = self.temperature, self.pressure
        V = M * math.sqrt(g * R * T)
        if self.reynolds_per_m is not None:
            p = self.reynolds_per_m * sutherland_viscosity(T) / V * R * T
        rho = p / (R * T)
        return FlowState(mach=M, velocity=V, p=p, T=T, rho=rho, gamma=g, gas_constant=R, model=self.model)


class ReferenceSpec(_Strict):
    """[reference]: reference length L [m], area S [m^2] or "auto", and the moment point
    (pivot) either in metres (`moment_point`) or in multiples of L (`moment_point_cal`)."""

    length: float = Field(gt=0, description="reference length L [m]")
    area: Union[float, Literal["auto"]] = "auto"
    moment_point: tuple[float, float, float] | None = Field(None, description="pivot [m], mesh frame")
    moment_point_cal: tuple[float, float, float] | None = Field(None, description="pivot [L]")

    @model_validator(mode="after")
    def _one_point(self) -> "ReferenceSpec":
        if (self.moment_point is None) == (self.moment_point_cal is None):
            raise ValueError("give exactly one of moment_point [m] or moment_point_cal [reference lengths]")
        if isinstance(self.area, float) and self.area <= 0:
            raise ValueError("area must be > 0 m^2 or \"auto\"")
        return self

    @property
    def pivot(self) -> tuple[float, float, float]:
        if self.moment_point is not None:
            return tuple(float(v) for v in self.moment_point)
        return tuple(float(v) * self.length for v in self.moment_point_cal)


class MotionSpec(_Strict):
    """[motion]: the forced oscillation. Exactly one of reduced_frequency (k = omega L/(2V)) or
    frequency_hz. `mode` and `alpha_deg` are the defaults of `fosc run`."""

    mode: Literal[MODES] = "pitch"  # type: ignore[valid-type]
    alpha_deg: float = Field(0.0, ge=-90, le=90)
    amplitude_deg: float = Field(1.0, gt=0, le=10)
    reduced_frequency: float | None = Field(None, gt=0, le=10)
    frequency_hz: float | None = Field(None, gt=0)
    cycles: int = Field(3, ge=1, le=1000)
    steps_per_cycle: int = Field(200, ge=8, le=100000)
    transient_cycles: int = Field(1, ge=0)
    #: time domain, periodic convergence: stop before `cycles` once the fitted damping term of the
    #: mode changes by less than this (relative) between two cycles (0 = always run all cycles)
    periodic_tol: float = Field(0.005, ge=0, lt=1)
    #: time_domain (default), lfd (linearised frequency domain, docs/lfd.md) or auto (LFD where
    #: the steady start converges, else the time domain); cycles/steps_per_cycle: time domain only
    method: Literal[METHODS] = "time_domain"  # type: ignore[valid-type]
    #: LFD: a mode whose motion is a combination of the other requested modes' (flap = pitch -
    #: plunge) gets the same combination of their responses instead of a linear solve of its own
    #: (fosc.lfd.composition); false solves every mode (to check the composition)
    lfd_compose: bool = True

    @model_validator(mode="after")
    def _check(self) -> "MotionSpec":
        if (self.reduced_frequency is None) == (self.frequency_hz is None):
            raise ValueError("give exactly one of reduced_frequency (k = omega L / (2 V)) or frequency_hz")
        if self.transient_cycles >= self.cycles:
            raise ValueError(f"transient_cycles ({self.transient_cycles}) must be < cycles ({self.cycles})")
        return self


class SweepSpec(_Strict):
    """[sweep]: defaults of `fosc sweep`."""

    alphas_deg: list[float] = Field(default_factory=lambda: [0.0])
    modes: list[Literal[MODES]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: list(OSCILLATING_MODES))


class MeshSpec(_Strict):
    """[mesh]: refinement level (the body geometry is in [body]); kind "rans" adds prism layers
    on the walls, [mesh.boundary_layer] checked by fosc.mesh.boundary_layer.BoundaryLayer."""

    level: Literal[MESH_LEVELS]  # type: ignore[valid-type]
    kind: Literal["euler", "rans"] = "euler"
    boundary_layer: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _layers_need_rans(self):
        if self.boundary_layer and self.kind != "rans":
            raise ValueError('[mesh.boundary_layer] is given but kind is not "rans"')
        return self


class SolverSpec(_Strict):
    """[solver]: registry name, adapter settings (checked by the adapter's settings_model),
    boundary condition per mesh marker, OpenMP threads (0 = cores / jobs)."""

    name: str = DEFAULT_SOLVER
    settings: dict[str, Any] = Field(default_factory=dict)
    boundary_conditions: dict[str, Literal[BC_KINDS]] = Field(  # type: ignore[valid-type]
        default_factory=dict)
    threads: int = Field(0, ge=0, le=1024)


class CaseSpec(_Strict):
    """A whole case spec file."""

    title: str = ""
    body: BodySpec
    flow: FlowSpec
    reference: ReferenceSpec
    motion: MotionSpec
    mesh: MeshSpec
    solver: SolverSpec = Field(default_factory=SolverSpec)
    sweep: SweepSpec = Field(default_factory=SweepSpec)
    cluster: ClusterSpec | None = None  # Slurm job options of `fosc sweep --executor slurm`
    _source: str = PrivateAttr("")  # file it was loaded from (not part of the spec JSON)

    @property
    def source(self) -> str:
        return self._source

    # --- resolved quantities --------------------------------------------------------------
    def flow_state(self) -> FlowState:
        return self.flow.state()

    @property
    def velocity(self) -> float:
        return self.flow_state().velocity

    @property
    def omega(self) -> float:
        if self.motion.frequency_hz is not None:
            return 2.0 * math.pi * self.motion.frequency_hz
        from fosc.motion import omega_from_reduced_frequency  # numpy: not needed to check a spec

        return omega_from_reduced_frequency(self.motion.reduced_frequency, self.velocity, self.reference.length)

    @property
    def by_lfd(self) -> bool:
        """An oscillating mode that --method lfd | auto solves in the frequency domain (the sweep
        groups these by angle into one LFD run)."""
        return self.motion.method != "time_domain" and self.motion.mode in OSCILLATING_MODES

    @property
    def frequency_hz(self) -> float:
        return self.omega / (2.0 * math.pi)

    @property
    def reduced_frequency(self) -> float:
        return self.omega * self.reference.length / (2.0 * self.velocity)

    def body_reference(self) -> dict[str, float] | None:
        """{"length", "area"} the mesh helper derives from the body geometry (None if unknown)."""
        try:
            from fosc import mesh as fmesh

            mod = fmesh._MODULES[self.body.kind]
            return dict(mod.reference(fmesh.resolve_params(self.body.kind, self.body.params)))
        except Exception:  # noqa: BLE001 - helper missing or incomplete: fall back below
            return None

    def reference_area(self, mesh=None) -> float:
        """S [m^2]; "auto": the body's own reference area (pi d^2/4 for anf and cone, chord x
        span for the plate), from the mesh helper's geometry when it provides one."""
        area = self.reference.area
        if area != "auto":
            return float(area)
        ref = self.body_reference()
        if ref and ref.get("area"):
            return float(ref["area"])
        p = self.body.params
        if self.body.kind in ("anf", "cone"):
            d = float(p.get("d", p.get("diameter", p.get("base_diameter", self.reference.length))))
            return math.pi * d * d / 4.0
        chord = float(p.get("chord", self.reference.length))
        span = getattr(mesh, "span", None) if mesh is not None else None
        span = float(span if span is not None else p.get("span", 1.0))
        return chord * span

    def boundary_conditions(self, markers, solver_defaults=None) -> dict[str, str]:
        """marker -> bc for every marker of the mesh: the spec's rule, else the solver's default
        (`solver_defaults`, SolverAdapter.default_boundary_conditions), else the kind the marker is
        named after; a marker with no rule is an error."""
        defaults = DEFAULT_BCS | dict(solver_defaults or {})
        out = {}
        for marker in markers:
            bc = self.solver.boundary_conditions.get(marker) or defaults.get(marker)
            if bc is None:
                raise FoscError(
                    f"solver.boundary_conditions: mesh marker {marker!r} has no boundary condition",
                    f"add `{marker} = \"wall\"` (one of {', '.join(BC_KINDS)}) to "
                    "[solver.boundary_conditions] of the case spec")
            out[marker] = bc
        return out

    @model_validator(mode="after")
    def _steady_only_bodies(self) -> "CaseSpec":
        if self.body.kind in STEADY_ONLY_BODIES:
            modes = [self.motion.mode, *self.sweep.modes]
            bad = [m for m in modes if m in OSCILLATING_MODES]
            if bad:
                raise ValueError(f"body {self.body.kind!r} has a steady problem only, not mode {bad[0]!r}: "
                                 'set [motion] mode = "steady" and [sweep] modes = ["steady"]')
        return self

    def to_json(self) -> str:
        return self.model_dump_json()

    def to_dict(self) -> dict[str, Any]:
        return json.loads(self.model_dump_json())
