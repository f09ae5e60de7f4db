"""Solver adapters, registered explicitly by name; the CLI's --solver choices come from here."""
from __future__ import annotations

from .base import CaseJob, FlowState, RawHistory, SolverAdapter
from .bundled import BundledAdapter
from .openfoam import OpenFOAMAdapter

REGISTRY: dict[str, type[SolverAdapter]] = {
    BundledAdapter.name: BundledAdapter,
    OpenFOAMAdapter.name: OpenFOAMAdapter,
}

DEFAULT_SOLVER = BundledAdapter.name


def get_adapter(name: str) -> SolverAdapter:
    from fosc.errors import FoscError

    try:
        return REGISTRY[name]()
    except KeyError:
        raise FoscError(f"unknown solver {name!r}", f"choose one of: {', '.join(REGISTRY)}") from None


__all__ = ["REGISTRY", "DEFAULT_SOLVER", "get_adapter", "CaseJob", "FlowState", "RawHistory", "SolverAdapter"]
