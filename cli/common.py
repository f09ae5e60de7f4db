"""Options and error handling shared by every sub-command."""
from __future__ import annotations

import contextlib
import functools
import signal
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated, Optional

import typer

from fosc.errors import FoscError
from fosc.executors import EXECUTORS
from fosc.names import FLOW_MODELS, MESH_LEVELS, METHODS, MODES
from fosc.solver_adapters import adapter_names

#: choices come from the single sources: fosc.names, the adapter and executor registries
Mode = Enum("Mode", {m: m for m in MODES}, type=str)
Solver = Enum("Solver", {name: name for name in adapter_names()}, type=str)
Level = Enum("Level", {lvl: lvl for lvl in MESH_LEVELS}, type=str)
Method = Enum("Method", {m: m for m in METHODS}, type=str)
Model = Enum("Model", {m: m for m in FLOW_MODELS}, type=str)
Executor = Enum("Executor", {name: name for name in EXECUTORS}, type=str)

CaseOpt = Annotated[str, typer.Option(
    "--case", "-c", metavar="FILE",
    help="Case spec: a TOML file or a packaged spec name (anf, plate, cone, smoke).")]
StudyOpt = Annotated[Path, typer.Option(
    "--study", "-s", metavar="DIR", file_okay=False, help="Study directory; fosc writes nowhere else.")]
LevelOpt = Annotated[Optional[Level], typer.Option("--level", help="Mesh level (default: the spec's [mesh] level).")]
SolverOpt = Annotated[Optional[Solver], typer.Option("--solver", help="Solver (default: the spec's [solver] name).")]
ThreadsOpt = Annotated[Optional[int], typer.Option(
    "--threads", min=1, help="OpenMP threads per solver process (default: cores / jobs).")]
MethodOpt = Annotated[Optional[Method], typer.Option(
    "--method", help="time_domain (time-accurate run + fit), lfd (linearised frequency domain) or auto "
                     "(LFD where the steady start converges, else the time domain); default: the spec's [motion] method.")]
ModelOpt = Annotated[Optional[Model], typer.Option(
    "--model", help="Flow model: euler (inviscid), laminar (Navier-Stokes) or sa (RANS, Spalart-Allmaras); "
                    "default: the spec's [flow] model.")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Recompute even if a finished result exists.")]

DEFAULT_CASE = "anf"
DEFAULT_STUDY = Path("study")


def value(choice):
    """Enum choice -> its string (None stays None)."""
    return None if choice is None else getattr(choice, "value", choice)


def err(text: str) -> None:
    typer.echo(text, err=True)


def one_line(text: str) -> str:
    """Control characters from the input (a newline in a CSV header, a tab) written as escapes,
    so that an error stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def report_error(exc: FoscError) -> None:
    err(f"error: {one_line(exc.message)}")
    if exc.hint:
        err(f"hint: {one_line(exc.hint)}")


class Terminated(KeyboardInterrupt):
    """SIGTERM (`kill`, a batch scheduler's time limit, a stopped service) taken like Ctrl-C: the
    running solver is stopped and what it computed is kept, instead of fosc dying and leaving the
    solver running on in the case directory."""


def on_sigterm(signum, frame) -> None:
    raise Terminated()


def handle_errors(fn):
    """FoscError -> `error:` / `hint:` on stderr and its exit code (2 bad input, 3 solver, 4 I/O)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except FoscError as exc:
            report_error(exc)
            raise typer.Exit(exc.exit_code) from None
        except OSError as exc:  # the filesystem refused (permissions, a file where a folder should be)
            report_error(FoscError(f"{exc.filename or 'file system'}: {exc.strerror or exc}",
                                   "check the path and its permissions", exit_code=4))
            raise typer.Exit(4) from None
        except KeyboardInterrupt as exc:
            # a second Ctrl-C or SIGTERM while the workers wind down ends fosc at once, with no
            # traceback from the interpreter's exit
            with contextlib.suppress(ValueError):  # not the main thread: nothing to restore
                signal.signal(signal.SIGINT, signal.SIG_DFL)
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
            terminated = isinstance(exc, Terminated)
            err("error: terminated (SIGTERM)" if terminated else "error: interrupted")
            err("hint: re-run the same command to resume (finished cases are skipped, "
                "the bundled solver restarts from its checkpoint)")
            raise typer.Exit(143 if terminated else 130) from None

    return wrapper


def stdout_console():
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


def stderr_console():
    from rich.console import Console

    return Console(stderr=True, highlight=False, soft_wrap=True)


def is_tty() -> bool:
    return sys.stderr.isatty()


def parse_list(text: str | None, kind: type = float, option: str = "--alphas") -> list | None:
    """'0,10,20' -> [0.0, 10.0, 20.0]; also accepts 'start:stop:step' for floats."""
    if text is None:
        return None
    items: list = []
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        if kind is float and part.count(":") == 2:
            try:
                a, b, c = (float(x) for x in part.split(":"))
            except ValueError:
                raise FoscError(f"{option}: {part!r} is not start:stop:step", "e.g. --alphas 0:80:10") from None
            if c <= 0:
                raise FoscError(f"{option}: step must be > 0 in {part!r}", "e.g. --alphas 0:80:10")
            import numpy as np

            items.extend(float(x) for x in np.arange(a, b + 0.5 * c, c))
            continue
        try:
            items.append(kind(part))
        except ValueError:
            raise FoscError(f"{option}: {part!r} is not a {'number' if kind is float else 'name'}",
                            f"give a comma separated list, e.g. {option} 0,10,20") from None
    return items
