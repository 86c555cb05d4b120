"""MkDocs hook: the command-line reference, generated from the argparse parsers at build time.

``docs/cli.md`` holds the marker ``<!-- cli-reference -->``; this hook replaces it with one
section per subcommand of ``mecanum-jax`` (usage, description, a table of every argument with
its default and choices), read from the parsers that ``mecanum_jax.cli`` builds. The reference
therefore cannot drift from the program: a new option appears in the next build.
"""

from __future__ import annotations

import argparse
import html
import os

MARKER = "<!-- cli-reference -->"


def _cell(text: str) -> str:
    return html.escape(" ".join(str(text).split())).replace("|", "&#124;")


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    metavar = ""
    if action.nargs != 0:
        metavar = action.metavar or (
            "{" + ",".join(map(str, action.choices)) + "}" if action.choices else action.dest.upper())
        metavar = " " + (" ".join(metavar) if isinstance(metavar, tuple) else str(metavar))
    return ", ".join(f"`{o}{metavar}`" for o in action.option_strings)


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS) or action.required:
        return ""
    return f"`{action.default}`"


def _expand(text: str, action: argparse.Action, prog: str) -> str:
    """The help text as argparse prints it: ``%(default)s`` filled in, ``%%`` made ``%``."""
    if "%" not in text:
        return text
    params = {**vars(action), "prog": prog}
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    return text % params


def _table(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| argument | default | meaning |", "|---|---|---|"]
    for action in parser._actions:  # argparse keeps no public list of a parser's arguments
        if isinstance(action, argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
            continue
        text = _expand(action.help or "", action, parser.prog)
        if action.choices and action.option_strings and action.nargs != 0:
            text += f" (one of: {', '.join(map(str, action.choices))})"
        rows.append(f"| {_flags(action)} | {_default(action)} | {_cell(text)} |")
    return rows


def _section(name: str, parser: argparse.ArgumentParser, level: str = "##") -> list[str]:
    lines = [f"{level} `{parser.prog}` {{ #{name} }}", ""]
    lines += ["```text", parser.format_usage().strip(), "```", ""]
    if parser.description:
        lines += [" ".join(parser.description.split()), ""]
    lines += _table(parser) + [""]
    if parser.epilog:
        lines += [" ".join(parser.epilog.split()), ""]
    return lines


def reference() -> str:
    """The Markdown of the whole reference: the top-level command, then each subcommand."""
    os.environ.setdefault("COLUMNS", "100")  # argparse wraps the usage at the terminal width
    from mecanum_jax import cli

    parser = cli._build_parser([])[0]  # with no command given, every subcommand is imported
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    lines = _section("mecanum-jax", parser)
    helps = {c.dest: _expand(c.help or "", c, parser.prog) for c in sub._choices_actions}
    lines += ["| command | what it does |", "|---|---|"]
    lines += [f"| [`{n}`](#{n}) | {_cell(helps.get(n, ''))} |" for n in sub.choices]
    lines.append("")
    for name, p in sub.choices.items():
        lines += _section(name, p)
    return "\n".join(lines)


def on_page_markdown(markdown: str, page, **kwargs) -> str:
    if page.file.src_uri != "cli.md":
        return markdown
    if MARKER not in markdown:
        raise ValueError(f"docs/cli.md lacks the marker {MARKER}")
    return markdown.replace(MARKER, reference())
