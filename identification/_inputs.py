"""The ``logs`` argument of the public functions (``fit``, ``choose_model``, ``calibrate``).

Each takes a [`mecanum_jax.logs.Log`][mecanum_jax.logs.Log], a path to a log (a ``str`` or ``os.PathLike``:
an MCAP file, a rosbag2 bag directory or a ROS 1 bag, read with ``read_log``'s default
options, or those the function names: ``calibrate`` reads no effort and requires ground
truth), or a list of them; anything else is a ``TypeError`` saying what it takes, raised
before any work (``fit(42)`` used to fail deep inside the fit with an ``AttributeError``).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

from mecanum_jax.logs import Log, read_log

WHAT = ("a mecanum_jax.logs.Log (what read_log returns), a path to a log (str or os.PathLike: "
        "read with read_log's default options; pass read_log(path, ...) for others), or a list "
        "of them")


def as_logs(logs: Any, name: str = "logs", **read: Any) -> list[Log]:
    """``logs`` as a list of [`Log`][mecanum_jax.logs.Log], paths read with ``read_log``.

    Args:
        logs: a Log, a path, or an iterable of them.
        name: how messages name the argument.
        **read: read options for the paths, over the defaults (``calibrate`` reads without
            effort and requires ground truth).

    Raises:
        TypeError: ``logs`` (or one of its items) is neither a Log nor a path.
        LogError: a path that cannot be read as a log (the message names it).
    """
    if isinstance(logs, Log | str | os.PathLike):
        logs = [logs]
    elif isinstance(logs, Mapping | bytes) or not isinstance(logs, Iterable):
        raise TypeError(f"{name} must be {WHAT}; got {type(logs).__name__}")
    out = []
    for i, lg in enumerate(logs):
        if isinstance(lg, str | os.PathLike):
            lg = read_log(lg, **read)
        elif not isinstance(lg, Log):
            raise TypeError(f"{name}[{i}] must be {WHAT.replace(', or a list of them', '')}; "
                            f"got {type(lg).__name__}")
        out.append(lg)
    return out
