"""`fosc import`: a history from another code (CSV) into the study, as if fosc had run it."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from .common import DEFAULT_CASE, DEFAULT_STUDY, CaseOpt, Mode, StudyOpt, handle_errors, value


@handle_errors
def command(
    csv_file: Annotated[Path, typer.Argument(metavar="FILE.csv", help="CSV with time, Cm (and CN, CA, theta...).")],
    mode: Annotated[Mode, typer.Option("--mode", "-m", help="The motion of the imported run.")],
    alpha: Annotated[float, typer.Option("--alpha", "-a", help="Mean angle of attack [deg].")],
    velocity: Annotated[Optional[float], typer.Option(
        "--velocity", help="Free-stream speed [m/s] (default: from --case).")] = None,
    reference_length: Annotated[Optional[float], typer.Option(
        "--reference-length", help="Reference length [m] (default: from --case).")] = None,
    frequency: Annotated[Optional[float], typer.Option(
        "--frequency", help="Oscillation frequency [Hz] (default: estimated from the motion).")] = None,
    transient_cycles: Annotated[int, typer.Option("--transient-cycles", min=0, help="Cycles to drop.")] = 1,
    name: Annotated[Optional[str], typer.Option("--name", help="Case name (default <mode>_a<alpha>).")] = None,
    case: CaseOpt = DEFAULT_CASE,
    study: StudyOpt = DEFAULT_STUDY,
) -> None:
    """Convert FILE.csv into STUDY/results/<case>.h5 so `fosc separate` uses it."""
    from fosc.errors import FoscError
    from fosc.importer import import_csv

    if not csv_file.is_file():
        raise FoscError(f"{csv_file}: file not found", "give the path of a CSV history")
    if not -90.0 <= alpha <= 90.0:
        raise FoscError(f"--alpha: {alpha:g} deg is outside the allowed range -90 <= alpha <= 90",
                        "give the mean angle of attack in degrees")
    if velocity is None or reference_length is None:
        from fosc.spec import load_spec

        spec = load_spec(case)
        velocity = velocity if velocity is not None else spec.velocity
        reference_length = reference_length if reference_length is not None else spec.reference.length
    path = import_csv(csv_file, value(mode), alpha, velocity, reference_length, Path(study),
                      frequency_hz=frequency, transient_cycles=transient_cycles, name=name)
    typer.echo(f"imported {csv_file} -> {path}")
