"""The ``mecanum-jax`` command: ``mecanum-jax SUBCOMMAND ...``.

Each subcommand lives in its own module exposing ``add_parser(subparsers)`` (which registers
the subcommand and sets ``func`` to a ``run(args) -> int``).

Errors: a [`mecanum_jax.MecanumError`][mecanum_jax.MecanumError] (an error the user can cause: a bad option, an
unreadable log, data that cannot support the computation, an output that cannot be written) or
an ``OSError`` prints as one line, exit status 2. Any other exception is a bug: one line saying
so, exit status 1. ``mecanum-jax --debug ...`` shows the traceback instead. Ctrl-C (SIGINT) and
SIGTERM both unwind as ``KeyboardInterrupt``, so every writer removes its temporary files;
they exit with 130 and 143.

Start-up: ``mecanum-jax --help``, ``mecanum-jax COMMAND --help`` and ``log-info`` import no JAX
(``import mecanum_jax`` is lazy, each subcommand module imports what it computes with inside
its ``run``, and the compilation cache, which imports JAX, is turned on after parsing and only
for a command that computes: a subcommand that does not sets ``uses_jax=False`` as a parser
default). Every subcommand parses with `Parser`: its logs may
stand anywhere on the line, and its ``--help`` groups the options by topic.

The program is `console` (the console script and ``python -m mecanum_jax.cli``): it
also manages the garbage collector and, for a command that sets ``exits_fast=True`` as a parser
default (``log-info``), the exit. `main`, called in a process of one's own, does neither
and always returns.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import importlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence

from mecanum_jax import MecanumError
from mecanum_jax.internal import one_line

from ._cache import no_cache_flag, turn_on
from ._help import HelpFormatter, Parser

# subcommand modules, imported lazily so `mecanum-jax paper` does not import mcap or optax
SUBCOMMANDS = {
    "paper": "mecanum_jax.cli._paper",
    "simulate": "mecanum_jax.cli._simulate",
    "log-info": "mecanum_jax.cli._log_info",
    "identify": "mecanum_jax.cli._identify",
    "montecarlo": "mecanum_jax.cli._montecarlo",
    "calibrate": "mecanum_jax.cli._calibrate",
    "excite": "mecanum_jax.cli._excite",
    "export": "mecanum_jax.cli._export",
}

EXIT_USER_ERROR, EXIT_BUG, EXIT_SIGINT, EXIT_SIGTERM = 2, 1, 128 + signal.SIGINT, 128 + signal.SIGTERM


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds (and cleans up) as Ctrl-C does."""


def _raise_terminated(signum, frame):
    raise Terminated()


@contextlib.contextmanager
def _sigterm_unwinds() -> Iterator[None]:
    """While inside, SIGTERM raises `Terminated` (main thread only; restored after)."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread (of the main interpreter): signals stay as they are
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _build_parser(argv: list[str]) -> tuple[argparse.ArgumentParser, list[str], bool]:
    """The parser, ``argv`` without the ``--no-cache`` it took out (it may stand anywhere),
    and whether it was given."""
    parser = argparse.ArgumentParser(
        prog="mecanum-jax",
        description="Dynamics of a four-wheeled mecanum robot (Hendzel & Rykala 2017) in JAX.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    argv, no_cache = no_cache_flag(parser, argv)  # the persistent compilation cache (_cache.py)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    wanted = next((a for a in argv if not a.startswith("-")), None)
    loaded = set()
    for module in SUBCOMMANDS.values():
        # import and register only the subcommand asked for; all of them when no (known)
        # command was given (for --help and the "invalid choice" message)
        if wanted in SUBCOMMANDS and SUBCOMMANDS[wanted] != module:
            continue  # not asked for: neither imported nor built (each parser costs start-up)
        if module in loaded:
            continue
        try:
            importlib.import_module(module).add_parser(sub)
            loaded.add(module)
        except ModuleNotFoundError as e:
            if not (e.name and module.startswith(e.name)):
                raise
    return parser, argv, no_cache


def _first_line(e: BaseException, limit: int | None = None) -> str:
    """The first non-empty line of ``e``'s message (cut at ``limit`` characters)."""
    line = next((one_line(x) for x in str(e).splitlines() if x.strip()), "") or type(e).__name__
    return line if limit is None or len(line) <= limit else line[: limit - 3] + "..."


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``mecanum-jax`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    parsed = _parse(argv)
    return EXIT_USER_ERROR if parsed is None else _execute(*parsed)


def console() -> None:
    """The ``mecanum-jax`` program: `main` on ``sys.argv[1:]``, then exit with its status.

    The cyclic garbage collector is off while the program starts (imports and parsing make no
    garbage cycles; its passes were ~6 ms of a ``log-info``) and back on for a command that
    computes. A command that only prints (``log-info``) keeps it off and ends the process with
    ``os._exit`` once stdout and stderr are flushed (no interpreter teardown: it imported no JAX
    and holds no open file); a flush that fails (a closed pipe) exits the usual way.

    Raises:
        SystemExit: always, with the exit status.
    """
    gc.disable()
    parsed = _parse(None)
    if parsed is None:
        sys.exit(EXIT_USER_ERROR)
    fast = getattr(parsed[0], "exits_fast", False)
    if not fast:
        gc.enable()
    rc = _execute(*parsed)
    if fast:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):
            sys.exit(rc)
        os._exit(rc)
    sys.exit(rc)


def _parse(argv: Sequence[str] | None) -> tuple[argparse.Namespace, bool] | None:
    """The parsed arguments of ``mecanum-jax argv`` and whether ``--no-cache`` was given; None
    (after printing the help) when no command was given."""
    parser, argv, no_cache = _build_parser(list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return None
    return args, no_cache


def _execute(args: argparse.Namespace, no_cache: bool) -> int:
    """Run the parsed command; its exit status (errors print as one line, module docstring)."""
    if getattr(args, "uses_jax", True):
        turn_on(no_cache)  # imports JAX: only for a command that computes
    prog = f"mecanum-jax {args.command}"
    try:
        with _sigterm_unwinds():
            return int(args.func(args) or 0)
    except KeyboardInterrupt as e:
        terminated = isinstance(e, Terminated)
        print(f"{prog}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return EXIT_SIGTERM if terminated else EXIT_SIGINT
    except (MecanumError, OSError) as e:
        if args.debug:
            raise
        print(f"{prog}: error: {_first_line(e)}", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as e:
        if args.debug:
            raise
        print(f"{prog}: internal error (a bug, please report it): {type(e).__name__}: {_first_line(e, 200)}; "
              f"run with --debug for the traceback", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":
    console()
