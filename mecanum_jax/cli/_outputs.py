"""How every ``mecanum-jax`` command treats its outputs and the inputs that size its work.

One rule, checked before anything is read or computed (each a one-line error, exit status 2):

* an output file that exists is refused unless ``--overwrite`` is given
  (``out/fit.json: --json exists; pass --overwrite to replace it``); with it the file is
  replaced whole, atomically;
* an output that is not a regular file (``/dev/full``, ``/dev/null``, a FIFO, a socket, a
  folder), that is one of the inputs, or that another output of the same run also names, is
  refused, whatever ``--overwrite`` says (``mecanum_jax.internal.check_output``);
* every file is written to a temporary beside the target and renamed when complete
  (``mecanum_jax.internal.atomic_write``): a full disk names the output that could not be
  written and leaves nothing half-written;
* a seed is an integer in ``0 .. 2**32 - 1`` (`MAX_SEED`), and the number of samples a
  rate times a duration asks for is bounded (`check_samples`), so that a mistyped
  ``--log-rate 1e6`` is refused in one line instead of running the machine out of memory.

A command adds ``--overwrite`` with `add_overwrite` and checks its outputs with
`check_outputs`.
"""

from __future__ import annotations

import argparse
import pathlib
from collections.abc import Iterable

MAX_SEED = 2**32 - 1  # jax.random.key and NumPy's generators take it (simulate: SEED + N - 1)
OVERWRITE = "--overwrite"


def add_overwrite(group, what: str = "an existing output file") -> None:
    """Add ``--overwrite`` to ``group`` (an argument group or parser).

    Args:
        group: where the option goes (the command's "outputs" group).
        what: what it lets the command replace, for the help text.
    """
    group.add_argument(OVERWRITE, action="store_true", help=f"replace {what} (refused otherwise)")


def check_outputs(outputs: Iterable[tuple[pathlib.Path | str | None, str]], inputs=(), *,
                  overwrite: bool) -> list[pathlib.Path]:
    """Check a command's output files before anything is computed; return them.

    Args:
        outputs: ``(path, option)`` pairs (``(args.json, "--json")``); a None path (the option
            not given) is skipped.
        inputs: the paths the run reads; no output may be one of them.
        overwrite: whether ``--overwrite`` was given (an existing regular file may be replaced).

    Returns:
        The output paths given, in order.

    Raises:
        OutputError: an output that exists (without ``--overwrite``), is not a regular file, is
            an input or another output, or whose folder is missing or not writable.
    """
    from mecanum_jax import OutputError
    from mecanum_jax.internal import check_output

    inputs = list(inputs)
    seen: dict[pathlib.Path, str] = {}
    out = []
    for path, what in outputs:
        if path is None:
            continue
        p = check_output(path, inputs, what=what)
        key = p.resolve()
        if key in seen:
            raise OutputError(p, f"{what} is also {seen[key]}: give each output its own file")
        seen[key] = what
        if p.exists() and not overwrite:
            raise OutputError(p, f"{what} exists; pass {OVERWRITE} to replace it")
        out.append(p)
    return out


def seed(text: str) -> int:
    """``--seed``: an integer in ``0 .. MAX_SEED`` (an ``argparse`` ``type=``)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (0 .. {MAX_SEED})") from None
    if not 0 <= n <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{text!r} must be in 0 .. {MAX_SEED} (2**32 - 1)")
    return n


def check_samples(option: str, value: float, samples: float, maximum: float, *, per: str,
                  bytes_per_sample: float | None = None) -> None:
    """Refuse a rate (or duration) that asks for more than ``maximum`` samples.

    Args:
        option: the option blamed (``"--log-rate"``).
        value: its value.
        samples: the number of samples the options ask for.
        maximum: the most allowed.
        per: the other option that makes ``samples``, for the message (``"over --duration 30 s"``).
        bytes_per_sample: the memory one sample takes [bytes], measured; the message then says
            how much memory the run would need.

    Raises:
        OptionError: ``samples`` is over ``maximum`` (one line naming the option and the bound).
    """
    from mecanum_jax import OptionError

    if samples <= maximum:
        return
    need = f" (about {samples * bytes_per_sample / 2**30:.2g} GiB of memory)" if bytes_per_sample else ""
    raise OptionError(option, value, f"{per} asks for {samples:.3g} samples{need}, more than the "
                      f"{maximum:.3g} allowed: lower one of them")
