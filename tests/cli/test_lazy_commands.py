"""The root command loads its commands lazily: ``evenergy --help`` lists them from a table, without
importing their modules, and the table says what the commands themselves say."""

from __future__ import annotations

import subprocess
import sys

import pytest
import typer
from typer.core import TyperCommand
from typer.testing import CliRunner

from evenergy.cli.app import COMMANDS, app, load_command


def _root():
    group = typer.main.get_command(app)
    return group, group.context_class(group, info_name="evenergy")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_listed_help_is_the_commands_own(name):
    cmd = load_command(name)
    stand_in = TyperCommand(name=name, help=COMMANDS[name][2])
    for limit in (40, 60, 200):
        assert stand_in.get_short_help_str(limit=limit) == cmd.get_short_help_str(limit=limit)
    assert cmd.name == name


def test_every_listed_command_resolves_and_none_is_missing():
    group, ctx = _root()
    names = group.list_commands(ctx)
    assert len(names) == len(set(names))
    assert set(COMMANDS) <= set(names)
    assert "warmup" in names  # the one command defined in the app module itself
    for name in names:
        cmd = group.get_command(ctx, name)
        assert cmd is not None and cmd.name == name
    assert group.get_command(ctx, "no-such-command") is None


def test_root_help_imports_no_command_module():
    code = (
        "import sys, io, contextlib\n"
        "from evenergy.cli.app import main\n"
        "sys.argv = ['evenergy', '--help']\n"
        "buf = io.StringIO()\n"
        "try:\n"
        "    with contextlib.redirect_stdout(buf):\n"
        "        main()\n"
        "except SystemExit:\n"
        "    pass\n"
        "print(buf.getvalue())\n"
        "print('MODULES', ' '.join(sorted(sys.modules)))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    text, _, modules = r.stdout.rpartition("MODULES ")
    loaded = set(modules.split())
    modules_of_commands = {f"evenergy.cli.{m}" for m, _, _ in COMMANDS.values()}
    assert not modules_of_commands & loaded
    assert not {"numpy", "pandas", "numba"} & loaded
    for name in COMMANDS:  # and still lists every command with its help
        assert f"  {name} " in text


def test_a_lazy_command_runs_and_shows_its_own_help():
    runner = CliRunner()
    r = runner.invoke(app, ["vehicles", "--json"])
    assert r.exit_code == 0 and "renault-zoe-q210" in r.output
    r = runner.invoke(app, ["vehicle", "new", "--help"])
    assert r.exit_code == 0 and "--motor-kw" in r.output
    r = runner.invoke(app, ["simulate", "--help"])
    assert r.exit_code == 0 and "--cycle" in r.output
