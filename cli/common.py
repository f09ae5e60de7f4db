"""Options and error handling shared by every sub-command."""
from __future__ import annotations

import functools
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from fosc.errors import FoscError
from fosc.motion import MODES
from fosc.solver_adapters import REGISTRY
from fosc.spec import MESH_LEVELS

#: choices come from the single sources: fosc.motion.MODES, solver_adapters.REGISTRY, mesh levels
Mode = Enum("Mode", {m: m for m in MODES}, type=str)
Solver = Enum("Solver", {name: name for name in REGISTRY}, type=str)
Level = Enum("Level", {lvl: lvl for lvl in MESH_LEVELS}, type=str)

CaseOpt = Annotated[str, typer.Option(
    "--case", "-c", metavar="FILE",
    help="Case spec: a TOML file or a packaged spec name (anf, plate, cone, smoke).")]
StudyOpt = Annotated[Path, typer.Option(
    "--study", "-s", metavar="DIR", help="Study directory; fosc writes nowhere else.")]
LevelOpt = Annotated[Optional[Level], typer.Option("--level", help="Mesh level (default: the spec's [mesh] level).")]
SolverOpt = Annotated[Optional[Solver], typer.Option("--solver", help="Solver (default: the spec's [solver] name).")]
ThreadsOpt = Annotated[Optional[int], typer.Option(
    "--threads", min=1, help="OpenMP threads per solver process (default: cores / jobs).")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Recompute even if a finished result exists.")]

DEFAULT_CASE = "anf"
DEFAULT_STUDY = Path("study")


def value(choice):
    """Enum choice -> its string (None stays None)."""
    return None if choice is None else getattr(choice, "value", choice)


def err(text: str) -> None:
    typer.echo(text, err=True)


def report_error(exc: FoscError) -> None:
    err(f"error: {exc.message}")
    if exc.hint:
        err(f"hint: {exc.hint}")


def handle_errors(fn):
    """FoscError -> `error:` / `hint:` on stderr and its exit code (2 bad input, 3 solver, 4 I/O)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except FoscError as exc:
            report_error(exc)
            raise typer.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            err("error: interrupted")
            err("hint: re-run the same command to resume (finished cases are skipped, "
                "the bundled solver restarts from its checkpoint)")
            raise typer.Exit(130) from None

    return wrapper


def stdout_console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


def stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def is_tty() -> bool:
    return sys.stderr.isatty()
