"""Sphinx extension: the command-line reference generated from the typer application.

``.. evenergy-cli::`` walks the click command tree behind ``evenergy.cli.app.app`` (typer ships
its own copy of click, so sphinx-click cannot read it) and writes, for every command, its usage line,
its help text and a table of its arguments and options with their defaults. A command added to the
application appears at the next build.
"""

from __future__ import annotations

from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles


def _command():
    import typer

    from evenergy.cli.app import app

    return typer.main.get_command(app)


def _ctx(cmd, name, parent=None):
    return type(cmd).context_class(cmd, info_name=name, parent=parent) if hasattr(type(cmd), "context_class") else None


def _rst_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace("*", "\\*").replace("`", "\\`").replace("|", "\\|").replace("_", "\\_")


def _param_rows(cmd, ctx) -> list[tuple[str, str, str]]:
    rows = []
    for p in cmd.params:
        if getattr(p, "hidden", False):
            continue
        if p.param_type_name == "argument":
            name = f"``{(p.name or '').upper()}``"
            help_ = getattr(p, "help", "") or ""
            default = ""
        else:
            rec = p.get_help_record(ctx)
            if rec is None:
                continue
            name = f"``{rec[0]}``"
            help_ = getattr(p, "help", "") or ""
            d = p.default
            default = "" if d is None or callable(d) or d == () or p.is_flag and d is False else f"``{d!r}``"
        if p.required:
            default = "*required*"
        rows.append((name, _rst_escape(" ".join(help_.split())), default))
    return rows


def _walk(cmd, path: list[str], parent_ctx, out: list[str]) -> None:
    ctx = cmd.context_class(cmd, info_name=path[-1], parent=parent_ctx)
    title = " ".join(path)
    out += [title, "~" * len(title) if len(path) > 1 else "-" * len(title), ""]
    helptext = (cmd.help or "").split("\f")[0].strip()
    if helptext:
        out += [_rst_escape(" ".join(par.split())) + "\n" for par in helptext.split("\n\n")]
    pieces = cmd.collect_usage_pieces(ctx)
    out += [".. code-block:: text", "", "   " + " ".join([title, *pieces]), ""]
    rows = _param_rows(cmd, ctx)
    if rows:
        out += [".. list-table::", "   :header-rows: 1", "   :widths: 30 55 15", "", "   * - argument or option"]
        out += ["     - help", "     - default"]
        for name, help_, default in rows:
            out += [f"   * - {name}", f"     - {help_ or ' '}", f"     - {default or ' '}"]
        out.append("")
    if hasattr(cmd, "list_commands"):  # a group: its commands as it resolves them (the root loads them lazily)
        for name in sorted(cmd.list_commands(ctx)):
            _walk(cmd.get_command(ctx, name), [*path, name], ctx, out)


def cli_lines() -> list[str]:
    """The reST of the reference, one line per item (the tests read it too)."""
    out: list[str] = []
    _walk(_command(), ["evenergy"], None, out)
    return out


class EvenergyCli(Directive):
    has_content = False

    def run(self) -> list[nodes.Node]:
        node = nodes.section()
        nested_parse_with_titles(self.state, StringList(cli_lines(), source="evenergy-cli"), node)
        return node.children


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("evenergy-cli", EvenergyCli)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
