"""JAX's persistent compilation cache for the ``mecanum-jax`` commands.

A second run of a command with the same shapes loads its compiled XLA programs from disk
instead of compiling them again. The cache lives in ``$XDG_CACHE_HOME/mecanum-jax/jax``
(``~/.cache/mecanum-jax/jax`` when ``XDG_CACHE_HOME`` is unset); ``MECANUM_JAX_CACHE=PATH``
moves it, ``MECANUM_JAX_CACHE=off`` or the flag ``--no-cache`` turns it off. Deleting the folder
clears it. The subfolder ``traces`` keeps traced programs (``jax.export``), so that a second
run skips tracing too (``mecanum_jax/_trace_cache.py``). Only the command-line program turns
them on: the library never changes JAX's configuration. Turning the cache on imports JAX, so the
dispatcher does it after parsing and only for a command that computes (not for ``--help`` or
``log-info``): `no_cache_flag` then `turn_on`; `use_cache` does both.

Two processes may share the folder: the cache is bounded (`MAX_BYTES`, least recently
used entries evicted), which makes JAX take a file lock (the ``filelock`` package) around every
read and write, and an entry that cannot be read is compiled again.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

TYPE_CHECKING = False  # typing.TYPE_CHECKING without importing typing
if TYPE_CHECKING:
    import pathlib

ENV = "MECANUM_JAX_CACHE"
OFF = ("off", "0", "no", "false", "none")
MAX_BYTES = 2 << 30  # 2 GiB
TRACES = "traces"  # subfolder of traced programs (mecanum_jax/_trace_cache.py)


def cache_dir(environ=None) -> pathlib.Path | None:
    """The cache folder from the environment, or None when it is turned off."""
    import pathlib  # here: pathlib (with urllib.parse) is 8 ms of a command's start-up

    environ = os.environ if environ is None else environ
    value = environ.get(ENV, "").strip()
    if value.lower() in OFF:
        return None
    if value:
        return pathlib.Path(value).expanduser()
    base = environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "mecanum-jax" / "jax"


def no_cache_flag(parser: argparse.ArgumentParser, argv: Sequence[str]) -> tuple[list[str], bool]:
    """Register ``--no-cache`` on ``parser``; ``(argv without it, whether it was given)``.

    ``--no-cache`` may stand anywhere before a ``--``; it is taken out of the returned argv.
    Imports nothing.
    """
    parser.add_argument("--no-cache", action="store_true",
                        help=f"do not use the compilation cache (also: {ENV}=off; {ENV}=PATH moves it)")
    argv = list(argv)
    end = argv.index("--") if "--" in argv else len(argv)
    off = "--no-cache" in argv[:end]
    return [a for i, a in enumerate(argv) if not (i < end and a == "--no-cache")], off


def turn_on(off: bool = False) -> None:
    """Turn JAX's persistent cache (and the trace cache) on in `cache_dir`, unless ``off``
    or the environment turns it off. Imports JAX.

    A folder that cannot be created leaves the cache off with a one-line note on stderr.
    """
    path = None if off else cache_dir()
    if path is None:
        return
    try:
        import filelock  # noqa: F401  (JAX locks a bounded cache with it)

        path.mkdir(parents=True, exist_ok=True)
    except (ImportError, OSError) as e:
        print(f"mecanum-jax: note: compilation cache off ({path}: {e})", file=sys.stderr)
        return
    import jax

    from mecanum_jax.internal import set_trace_directory

    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # every program
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    try:
        set_trace_directory(path / TRACES)  # traced programs beside the compiled ones
    except OSError as e:
        print(f"mecanum-jax: note: trace cache off ({path / TRACES}: {e})", file=sys.stderr)


def use_cache(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """Register ``--no-cache`` on ``parser`` and turn the cache on unless it is off
    (`no_cache_flag`, then `turn_on`); returns argv without ``--no-cache``."""
    argv, off = no_cache_flag(parser, argv)
    turn_on(off)
    return argv
