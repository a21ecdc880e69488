"""The command line's failures: exactly one ``error:`` line on standard error, a non-zero status, no traceback."""

from __future__ import annotations

import importlib
import sys

import pytest

# the module (the package re-exports the Typer object under the same name)
cli_app = importlib.import_module("evenergy.cli.app")


def run_main(monkeypatch, capsys, *args):
    monkeypatch.setattr(sys, "argv", ["evenergy", *args])
    monkeypatch.delenv("EVENERGY_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exit_info:
        cli_app.main()
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ") and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["simulate", "--bogus"], "evenergy simulate: No such option: --bogus"),
        (["nosuchcommand"], "No such command 'nosuchcommand'"),
        (
            ["simulate", "--cycle", "udds", "--payload-kg", "heavy"],
            "evenergy simulate: Invalid value for '--payload-kg'",
        ),
    ],
)
def test_usage_errors_are_one_line_naming_the_command(monkeypatch, capsys, args, needle):
    code, out, err = run_main(monkeypatch, capsys, *args)
    assert code == 2 and out == ""
    assert needle in one_error_line(err)


def test_an_os_error_names_the_file(monkeypatch, capsys, tmp_path):
    def refuse():
        raise OSError(28, "No space left on device", str(tmp_path / "out.parquet"))

    monkeypatch.setattr(cli_app, "app", _app_with("vehicles", refuse))
    code, _, err = run_main(monkeypatch, capsys, "vehicles")
    assert code == 1
    assert one_error_line(err) == f"error: {tmp_path / 'out.parquet'}: No space left on device"


def test_an_interruption_says_so_and_exits_130(monkeypatch, capsys):
    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_app, "app", _app_with("vehicles", interrupted))
    code, _, err = run_main(monkeypatch, capsys, "vehicles")
    assert code == 130 and one_error_line(err) == "error: interrupted, nothing written"


def test_an_unexpected_exception_is_one_line_not_a_traceback(monkeypatch, capsys):
    def broken():
        raise RuntimeError("something\nunexpected")

    monkeypatch.setattr(cli_app, "app", _app_with("vehicles", broken))
    code, _, err = run_main(monkeypatch, capsys, "vehicles")
    assert code == 70
    line = one_error_line(err)
    assert "internal error, RuntimeError: something unexpected" in line and "EVENERGY_DEBUG=1" in line


def test_debug_shows_the_traceback(monkeypatch, capsys):
    def broken():
        raise RuntimeError("boom")

    monkeypatch.setattr(cli_app, "app", _app_with("vehicles", broken))
    monkeypatch.setattr(sys, "argv", ["evenergy", "vehicles"])
    monkeypatch.setenv("EVENERGY_DEBUG", "1")
    with pytest.raises(RuntimeError, match="boom"):
        cli_app.main()


def test_output_path_that_is_a_directory_is_refused_with_its_name(monkeypatch, capsys, tmp_path):
    code, _, err = run_main(monkeypatch, capsys, "simulate", "--cycle", "udds", "--out", str(tmp_path))
    assert code != 0
    assert str(tmp_path) in one_error_line(err)


def _app_with(name, fn):
    import typer

    app = typer.Typer(add_completion=False, pretty_exceptions_enable=False)
    app.command(name)(fn)

    @app.callback()
    def _root() -> None:
        pass

    return app
