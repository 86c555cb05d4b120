"""The read flags of ``log-info`` and ``identify``, generated from the fields of ``ReadOptions``.

Each field of [`mecanum_jax.logs.ReadOptions`][mecanum_jax.logs.ReadOptions] gives one flag ``--field-name`` (or the
``flag`` its metadata names) with the field's default and help text; its metadata ``kind``
picks the parser (``names``, ``signs``, ``scales``, ``frames``, ``count``, ``positive``,
``nonnegative``, ``topic`` where 'none' means None, ``on`` / ``off`` switches) and ``choices``
the allowed values. A field whose metadata says ``cli=False`` has no flag.
`read_options` turns the parsed flags back into ``read_log`` keyword arguments, so a new
read option needs no new CLI code.
"""

from __future__ import annotations

import argparse
import dataclasses

from mecanum_jax.cli._options import number


def joint_names(text: str) -> tuple[str, ...]:
    """``FL,FR,RL,RR``: four distinct joint names (also ``simulate --joints``)."""
    names = tuple(s.strip() for s in text.split(","))
    if len(names) != 4 or not all(names) or len(set(names)) != 4:
        raise argparse.ArgumentTypeError(f"need four distinct comma-separated names, got {text!r}")
    return names


def _frames(text: str) -> tuple[str, str]:
    names = tuple(s.strip() for s in text.split(","))
    if len(names) != 2 or not all(names):
        raise argparse.ArgumentTypeError(f"need PARENT,CHILD frame ids, got {text!r}")
    return names


def _numbers(text: str, *, signs: bool) -> tuple[float, ...]:
    try:
        v = tuple(number(s, "value") for s in text.split(","))
    except argparse.ArgumentTypeError:
        v = ()
    ok = len(v) in (1, 4) and all((x in (-1.0, 1.0)) if signs else x != 0 for x in v)
    if not ok:
        what = "+1/-1" if signs else "a finite non-zero number"
        raise argparse.ArgumentTypeError(f"need {what}, or four of them comma-separated: {text!r}")
    return v if len(v) == 4 else v * 4


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 2**63:
        raise argparse.ArgumentTypeError(f"need a whole number >= 1, got {text!r}")
    return n


_TYPES = {  # kind -> (flag -> parser)
    "names": lambda flag: joint_names,
    "frames": lambda flag: _frames,
    "signs": lambda flag: lambda s: _numbers(s, signs=True),
    "scales": lambda flag: lambda s: _numbers(s, signs=False),
    "count": lambda flag: _count,
    "positive": lambda flag: lambda s: number(s, flag, positive=True),
    "nonnegative": lambda flag: lambda s: number(s, flag, positive=True, allow_zero=True),
    "topic": lambda flag: lambda s: None if s.lower() == "none" else s,
}


_METAVARS = {"names": "A,B,C,D", "frames": "PARENT,CHILD", "signs": "SIGN[,...]", "scales": "X[,...]",
             "count": "N", "positive": "X", "nonnegative": "X", "topic": "TOPIC|none"}  # fallbacks


def _flag(f: dataclasses.Field) -> str:
    return f.metadata.get("flag", "--" + f.name.replace("_", "-"))


def add_read_arguments(p) -> None:
    """Add one flag per [`ReadOptions`][mecanum_jax.logs.ReadOptions] field to a parser, in its
    argument group "reading the log"."""
    from mecanum_jax.logs import ReadOptions

    from ._help import READING

    p = p.add_argument_group(READING, "how the log's fields are read (mecanum_jax.logs.ReadOptions)")
    for f in dataclasses.fields(ReadOptions):
        md = f.metadata
        if md.get("cli", True) is False:
            continue
        kind = md.get("kind")
        if kind in ("on", "off"):
            p.add_argument(_flag(f), dest=f.name, action="store_false" if kind == "off"
                           else "store_true", default=f.default, help=md["help"])
            continue
        kw = {"dest": f.name, "help": md["help"]}
        if "choices" in md:
            kw["choices"] = md["choices"]
        if kind in _TYPES:
            kw["type"] = _TYPES[kind](_flag(f))
        if "metavar" in md:
            kw["metavar"] = md["metavar"]
        elif "choices" not in md:
            kw["metavar"] = _METAVARS.get(kind, "VALUE")
        kw["default"] = f.default
        p.add_argument(_flag(f), **kw)


def read_options(args) -> dict:
    """``read_log`` keyword arguments from the parsed read flags (also for ``identify``)."""
    from mecanum_jax.logs import ReadOptions

    return {f.name: getattr(args, f.name) for f in dataclasses.fields(ReadOptions)
            if f.metadata.get("cli", True) is not False}
