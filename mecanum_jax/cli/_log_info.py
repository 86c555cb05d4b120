"""``mecanum-jax log-info``: describe a log and say, per command, whether it can feed it.

Exit status 0 when ``read_log`` with the options given reads the log (each command's verdict
is printed), 1 when the file is readable but its content gives no log with those options (the
reason is printed), 2 when the file cannot be read (one line, from the dispatcher).
"""

from __future__ import annotations

import os
import sys

from mecanum_jax.cli._read_flags import add_read_arguments, read_options


def add_parser(sub) -> None:
    """Register ``log-info``."""
    i = sub.add_parser(
        "log-info",
        help="describe an MCAP log, rosbag2 bag or ROS 1 bag",
        description="Print duration, topics with rates and types, the wheel joints and their "
        "mapping, units, effort, ground truth, time base problems, and per command "
        "(identify, calibrate, simulate) whether the log can feed it and why (exit status 1 "
        "when its content gives no log, 2 when the file cannot be read).")
    i.add_argument("log", metavar="FILE.mcap|BAG_DIR|FILE.bag",
                   help="the log (anywhere on the line)")
    add_read_arguments(i)
    i.set_defaults(func=run_log_info, uses_jax=False, exits_fast=True)  # NumPy only; prints only


def run_log_info(args) -> int:
    """Print a log's summary; 0 if its wheel data read into a log, 1 if not."""
    if "numpy" not in sys.modules:
        # reading a log does no linear algebra: NumPy's OpenBLAS need not start its thread pool
        # (a third of `import numpy` on a busy 2-core machine; a variable the user set is kept)
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from mecanum_jax.logs import inspect_log

    info = inspect_log(args.log, **read_options(args))
    print(info.summary())
    return 0 if info.readable else 1
