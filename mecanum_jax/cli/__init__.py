"""The ``mecanum-jax`` command: ``mecanum-jax SUBCOMMAND ...``.

Each subcommand lives in its own module exposing ``add_parser(subparsers)`` (which registers
the subcommand and sets ``func`` to a ``run(args) -> int``). Errors a user can cause
(``ValueError``, ``OSError``) print one line and exit 2; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ._cache import use_cache

# subcommand modules, imported lazily so `mecanum-jax paper` does not import mcap or optax
SUBCOMMANDS = {
    "paper": "mecanum_jax.cli._paper",
    "simulate": "mecanum_jax.cli._logs",
    "log-info": "mecanum_jax.cli._logs",
    "identify": "mecanum_jax.cli._identify",
    "montecarlo": "mecanum_jax.cli._montecarlo",
}


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="mecanum-jax",
        description="Dynamics of a four-wheeled mecanum robot (Hendzel & Rykala 2017) in JAX.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    argv = use_cache(parser, argv)  # the persistent compilation cache (_cache.py)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = next((a for a in argv if not a.startswith("-")), None)
    loaded = set()
    for name, module in SUBCOMMANDS.items():
        # register every available subcommand for --help; import only the one asked for,
        # plus the rest when no (known) command was given
        if wanted in SUBCOMMANDS and SUBCOMMANDS[wanted] != module:
            sub.add_parser(name, help=f"(see mecanum-jax {name} --help)", add_help=False)
            continue
        if module in loaded:
            continue
        try:
            importlib.import_module(module).add_parser(sub)
            loaded.add(module)
        except ModuleNotFoundError as e:
            if not (e.name and module.startswith(e.name)):
                raise
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError, KeyError) as e:
        if args.debug:
            raise
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"mecanum-jax {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mecanum-jax {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
