"""The exceptions of mecanum-jax: one base, a subclass per kind of problem.

Every error a user can cause (a bad option, an unreadable log, data that cannot support what
was asked, an output that cannot be written) is a [`MecanumError`][mecanum_jax.MecanumError] whose message is one
line naming the value or file and the problem. Each kind also subclasses the built-in
exception it refines (``ValueError`` or ``OSError``), so ``except ValueError`` keeps working.
The ``mecanum-jax`` command prints these as one line and exits with status 2; any other
exception is a bug and is reported as one (``--debug`` shows the traceback).

The tree follows the ``mcap`` package's reader (one base, a subclass per kind), so tests match
types, not message strings::

    MecanumError
    |-- OptionError(ValueError)   an argument or option outside its allowed range or type
    |-- LogError(ValueError)      a log that cannot be read or used (``mecanum_jax.logs``)
    |-- DataError(ValueError)     data that cannot support the computation asked of it
    `-- OutputError(OSError)      an output path that cannot be written, or would destroy an input
"""

from __future__ import annotations

import os


def one_line(text: object) -> str:
    """``text`` with every run of whitespace (newlines included) made one space."""
    return " ".join(str(text).split())


class MecanumError(Exception):
    """Base of every error a user of mecanum-jax can cause; the message is one line.

    Args:
        message: the message; every run of whitespace (newlines included) becomes one space.
    """

    def __init__(self, message: object = ""):
        super().__init__(one_line(message))


class OptionError(MecanumError, ValueError):
    """An argument or option whose value is outside what it allows.

    The message reads ``name = value: allowed``, e.g. ``dt = 0.0: must be finite and > 0``.

    Args:
        name: the argument or option (``"dt"``, ``"--kp"``).
        value: the value given.
        allowed: what the value may be, one line.
    """

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        # a description such as "<array of shape (2,)>" is shown as it is, a value by its repr
        shown = value if isinstance(value, str) and value.startswith("<") and value.endswith(">") else repr(value)
        super().__init__(f"{name} = {shown}: {allowed}")


class LogError(MecanumError, ValueError):
    """A log file that cannot be read, or cannot be used: the message names file and problem.

    Args:
        path: the file or bag directory concerned.
        problem: what is wrong with it, one line.
    """

    def __init__(self, path: str | os.PathLike | None, problem: str):
        self.path = str(path) if path is not None else ""
        self.problem = one_line(problem)
        super().__init__(f"{self.path}: {self.problem}" if self.path else self.problem)


class DataError(MecanumError, ValueError):
    """Data that cannot support what was asked of it (a log that cannot identify a parameter).

    Args:
        message: one line naming the data and the problem.
    """


class OutputError(MecanumError, OSError):
    """An output that cannot be written, or whose writing would destroy an input.

    Args:
        path: the output path concerned.
        problem: what is wrong, one line.
    """

    def __init__(self, path: str | os.PathLike, problem: str):
        self.path = str(path) if path is not None else ""
        MecanumError.__init__(self, f"{self.path}: {problem}" if self.path.strip() else problem)
