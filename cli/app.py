"""`fosc`: forced-oscillation CFD studies (pitch, plunge, flap) and dynamic stability derivatives.

Each sub-command lives in its own module; `main()` is the console script.
"""
from __future__ import annotations

import sys

import typer
from typer.core import TyperGroup

from fosc.errors import FoscError

from . import demo, doctor, estimate, import_, mesh, report, run, separate, sweep
from .common import report_error

from typer import Abort

try:  # typer >= 0.2x carries its own copy of click
    from typer._click.exceptions import NoArgsIsHelpError, UsageError
except ImportError:  # pragma: no cover
    from click.exceptions import NoArgsIsHelpError, UsageError


class OneLineErrors(TyperGroup):
    """Usage errors (a bad option value, an unknown option) as one `error:` line and a `hint:`,
    like every other bad input, instead of click's usage block."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except NoArgsIsHelpError as exc:  # bare `fosc`: the help text
            exc.show()
            sys.exit(exc.exit_code)
        except UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "fosc"
            report_error(FoscError(exc.format_message().replace("\n", " "), f"see `{where} --help`"))
            sys.exit(exc.exit_code)
        except Abort:
            report_error(FoscError("aborted"))
            sys.exit(1)
        sys.exit(rv if isinstance(rv, int) else 0)


app = typer.Typer(
    cls=OneLineErrors,
    name="fosc",
    help=(
        "Forced-oscillation CFD: run pitching, plunging and flapping cases of a case spec and "
        "extract the dynamic stability derivatives (Cm_alpha, Cmq, Cm_alphadot).\n\n"
        "Typical use: `fosc mesh`, `fosc sweep --alphas 0,10,20`, `fosc separate`, `fosc report`. "
        "Commands that set up or run cases take --case FILE (default: the packaged ANF spec); every "
        "command takes --study DIR (default ./study); separate and report work from the histories, "
        "which carry their own spec. Exit codes: 0 ok, 2 bad input, 3 solver failure, 4 I/O error."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        from fosc import __version__

        typer.echo(f"fosc {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the fosc version and exit.")) -> None:
    """fosc: forced-oscillation CFD studies."""


app.command("mesh")(mesh.command)
app.command("run")(run.command)
app.command("sweep")(sweep.command)
app.command("separate")(separate.command)
app.command("report")(report.command)
app.command("estimate")(estimate.command)
app.command("import")(import_.command)
app.command("doctor")(doctor.command)
app.command("demo")(demo.command)


def main() -> None:
    import signal

    from .common import on_sigterm

    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        app()
    except FoscError as exc:  # normally handled in each command; this is the safety net
        report_error(exc)
        sys.exit(exc.exit_code)


if __name__ == "__main__":  # pragma: no cover
    main()
