"""How every ``mecanum-jax`` command parses and shows its options: one parser class, one layout.

* `Parser` (the subcommands' parser class) parses with ``parse_known_intermixed_args``:
  the logs may stand anywhere on the line (``identify a.mcap --per-log b.mcap``), and an option
  taking several logs (``calibrate --validate A B``) ends at the next option or ``--``
  (``calibrate --validate held_out.mcap -- fit.mcap``). (A log whose name starts with ``-``
  is not read after ``--`` in this mode on Python 3.11: pass it as ``./-name.mcap``.)
* A value that starts with a minus sign and a digit (``--start -1,0,0``, ``--alpha -1e-3``)
  is the value of the option before it when that option takes one value (argparse alone
  reads ``-1,0,0`` as an unknown option and asks for ``--start=-1,0,0``).
* `HelpFormatter` shows an option's default once: not where it is None, a switch's
  True/False, or where the help text already says its default.
* `groups` makes the argument groups a command's options go into (model, fit, reading
  the log, outputs, ...), so that ``--help`` reads by topic.
"""

from __future__ import annotations

import argparse
import os
import re
import sys

# the groups a command's --help shows, in this order (a command uses the ones it needs)
MODEL, FIT, VALIDATION, SIMULATION, SENSOR, PATH, INTEGRATION, STUDY, DESIGN, LIMITS, READING, \
    OUTPUTS = ("model", "fit", "validation", "simulation", "sensor realism", "path", "integration",
               "study", "design", "limits", "reading the log", "outputs")


class HelpFormatter(argparse.HelpFormatter):
    """``(default: X)`` after an option's help, once, and only where it says something.

    Left out where the default is None (nothing given), a bool (a switch: present or not),
    an empty list, or where the help text already names its default.

    The width is the terminal's, as ``argparse`` finds it, without importing ``shutil``
    (which imports ``bz2`` and ``lzma``: a few milliseconds of every command's start-up, since
    ``add_argument`` makes a formatter to check each option).
    """

    def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                 width: int | None = None):
        super().__init__(prog, indent_increment, max_help_position,
                         _columns() - 2 if width is None else width)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        d = action.default
        if (not action.option_strings or action.nargs == 0 or d is None or d is argparse.SUPPRESS
                or isinstance(d, bool) or d == [] or "default" in text.lower()):
            return text
        return (text + " " if text else "") + "(default: %(default)s)"


def _columns() -> int:
    """The terminal's width in columns: ``$COLUMNS``, else the terminal of stdout, else 80
    (what ``shutil.get_terminal_size`` returns)."""
    try:
        columns = int(os.environ["COLUMNS"])
    except (KeyError, ValueError):
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns if columns > 0 else 80


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose positionals may be intermixed with options, with
    `HelpFormatter` (a ``formatter_class`` passed to it is replaced: one layout for all)."""

    def __init__(self, *args, **kwargs):
        kwargs["formatter_class"] = HelpFormatter
        super().__init__(*args, **kwargs)
        self._intermixing = False

    def parse_known_args(self, args=None, namespace=None):
        """Options first (positionals deactivated), then the positionals from what is left
        (``argparse``'s intermixed parsing; the dispatcher calls this for the subcommand)."""
        args = _negative_values(self, sys.argv[1:] if args is None else list(args))
        if self._intermixing or any(a.nargs in (argparse.PARSER, argparse.REMAINDER)
                                    for a in self._get_positional_actions()):
            return super().parse_known_args(args, namespace)
        self._intermixing = True
        try:
            return self.parse_known_intermixed_args(args, namespace)
        finally:
            self._intermixing = False


_NEGATIVE = re.compile(r"-\.?\d")  # a negative number, or a list starting with one


def _negative_values(parser: argparse.ArgumentParser, args: list[str]) -> list[str]:
    """``args`` with each ``--opt -1,0,0`` written ``--opt=-1,0,0`` where ``--opt`` (or its
    unique abbreviation) takes exactly one value; everything after ``--`` is left as it is."""
    actions = parser._option_string_actions  # argparse has no public table of its options
    out = []
    i = 0
    while i < len(args):
        a = args[i]
        if a == "--":
            out.extend(args[i:])
            break
        nxt = args[i + 1] if i + 1 < len(args) else None
        if (nxt is not None and a.startswith("-") and "=" not in a and _NEGATIVE.match(nxt)
                and nxt not in actions):
            names = [a] if a in actions else [n for n in actions if parser.allow_abbrev and
                                               a.startswith("--") and n.startswith(a)]
            takes = {actions[n] for n in names}
            if len(takes) == 1 and next(iter(takes)).nargs in (None, "?"):
                out.append(f"{a}={nxt}")
                i += 2
                continue
        out.append(a)
        i += 1
    return out


def groups(parser: argparse.ArgumentParser, *titles: str) -> dict[str, argparse._ArgumentGroup]:
    """Argument groups of ``parser`` by title, created in the order given."""
    return {t: parser.add_argument_group(t) for t in titles}
