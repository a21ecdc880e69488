"""The ``evenergy`` command: a thin face over the Python API.

Every verb calls a function of the package; errors of the project (:class:`evenergy.errors.EvEnergyError`)
are printed as one line on standard error with a non-zero exit status, never as a traceback.
Heavy modules are imported inside the commands so that ``evenergy --help`` starts quickly.

One module per command group: :mod:`~evenergy.cli.vehicles`, :mod:`~evenergy.cli.cycles`,
:mod:`~evenergy.cli.simulate`, :mod:`~evenergy.cli.dataset`, :mod:`~evenergy.cli.fit`,
:mod:`~evenergy.cli.logs` (import, calibrate, validate), :mod:`~evenergy.cli.predict` (predict, range,
sweep), :mod:`~evenergy.cli.reproduce`; what they share is in :mod:`~evenergy.cli.common`.
"""

from __future__ import annotations

import sys

import typer

from evenergy.cli import cycles, dataset, fit, logs, predict, reproduce, simulate, vehicles
from evenergy.cli.common import PLAIN_HELP
from evenergy.errors import EvEnergyError

app = typer.Typer(
    name="evenergy",
    help="Electric-vehicle trip energy and range prediction.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=PLAIN_HELP,
)


def _print_version(value: bool) -> None:
    if value:
        from evenergy.version import __version__

        typer.echo(f"evenergy {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="print the version and exit"
    ),
) -> None:
    pass


app.add_typer(vehicles.vehicle_app, name="vehicle")
app.add_typer(cycles.cycles_app, name="cycles")
app.add_typer(fit.fit_app, name="fit")
app.command("vehicles")(vehicles.vehicles_cmd)
app.command("simulate")(simulate.simulate_cmd)
app.command("dataset")(dataset.dataset_cmd)
app.command("import")(logs.import_cmd)
app.command("calibrate")(logs.calibrate_cmd)
app.command("validate")(logs.validate_cmd)
app.command("predict")(predict.predict_cmd)
app.command("range")(predict.range_cmd)
app.command("sweep")(predict.sweep_cmd)
app.command("reproduce")(reproduce.reproduce_cmd)


def _usage_message(exc: Exception) -> str:
    """A command-line usage error (click's, as typer raises it) as one line naming the command."""
    ctx = getattr(exc, "ctx", None)
    where = getattr(ctx, "command_path", None) or "evenergy"
    text = " ".join(str(exc.format_message()).split())  # type: ignore[attr-defined]
    return f"error: {where}: {text} (see '{where} --help')"


INTERRUPTED = "interrupted, nothing written"


def main() -> None:
    """Entry point: :func:`_main`; a failure also removes the output folders the command created."""
    import warnings

    from evenergy._util.io import remove_created_dirs

    # Python warnings are held back: printed as one "warning:" line each after a success, dropped
    # when the command fails (its one "error:" line says what matters)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            _main()
        except SystemExit as exc:
            if exc.code not in (0, None):
                remove_created_dirs()
                raise
            _print_warnings(caught)
            raise
        except BaseException:
            remove_created_dirs()
            raise
    _print_warnings(caught)


def _print_warnings(caught) -> None:
    seen = set()
    for w in caught:
        text = f"warning: {' '.join(str(w.message).split())}"
        if text not in seen:
            seen.add(text)
            typer.echo(text, err=True)


def _main() -> None:
    """Entry point: run the app, turning every failure into one line on standard error.

    Project errors (:class:`evenergy.errors.EvEnergyError`) print their message; usage errors name the
    command; an operating-system error names the file (a directory for a file, a read-only file system, a
    full disk); an interruption (SIGINT) says so and exits 130, a termination (SIGTERM) exits 143, both
    after the temporary files of the writes in progress are removed. Anything else is an internal error: one line that
    names the exception (``EVENERGY_DEBUG=1`` shows its traceback instead).
    """
    import os

    from evenergy._util.io import Terminated, _cleanup_pending, install_termination_handler

    previous = install_termination_handler()
    try:
        rv = app(standalone_mode=False, prog_name="evenergy")
        if isinstance(rv, int) and rv != 0:  # typer.Exit(code) returns its code in this mode
            sys.exit(rv)
    except EvEnergyError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(exc.exit_code)
    except (typer.Abort, KeyboardInterrupt):
        _cleanup_pending()
        typer.echo(f"error: {INTERRUPTED}", err=True)
        sys.exit(130)
    except Terminated:
        _cleanup_pending()
        typer.echo(f"error: {INTERRUPTED} (terminated)", err=True)
        sys.exit(143)
    except SystemExit as exc:
        if exc.code == 130:  # the command-line parser's own answer to an interruption
            typer.echo(f"error: {INTERRUPTED}", err=True)
        raise
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except OSError as exc:
        if os.environ.get("EVENERGY_DEBUG"):
            raise
        name = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"error: {name}{exc.strerror or exc}", err=True)
        sys.exit(1)
    except Exception as exc:
        code = getattr(exc, "exit_code", None)
        if hasattr(exc, "format_message") and isinstance(code, int):
            typer.echo(_usage_message(exc), err=True)
            sys.exit(code)
        if os.environ.get("EVENERGY_DEBUG"):
            raise
        typer.echo(
            f"error: internal error, {type(exc).__name__}: {' '.join(str(exc).split())} "
            "(EVENERGY_DEBUG=1 shows the traceback)",
            err=True,
        )
        sys.exit(70)
    finally:
        if previous is not None:  # an in-process caller (a test, a notebook) gets its handler back
            import signal

            signal.signal(signal.SIGTERM, previous)


from evenergy.cli import charge, plan, serve, vehicle_new  # noqa: E402  (commands in their own modules, registered here)

charge.register(app)
plan.register(app)
serve.register(app)
vehicle_new.register(app)


@app.command("warmup")
def _warmup_cmd(
    processes: int = typer.Option(0, "--processes", help="compile in N processes (0: one per core)"),
) -> None:
    """Compile every numba kernel once into the disk cache (run at install; later commands start warm)."""
    from evenergy.cli.warmup import warmup_cli  # not imported with the app: python -m evenergy.cli.warmup runs it

    warmup_cli(processes)


__all__ = [
    "app",
    "main",
]


if __name__ == "__main__":  # pragma: no cover
    main()
