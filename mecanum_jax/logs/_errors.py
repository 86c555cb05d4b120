"""The one exception the log modules raise for bad or unusable input."""

from __future__ import annotations

import os


class LogError(ValueError):
    """A log file that cannot be read, or cannot be used: the message names file and problem.

    Subclasses ``ValueError``, so the ``mecanum-jax`` command prints it as one line and exits
    with status 2 (traceback only with ``--debug``).

    Attributes:
        path: the file or bag directory concerned.
        problem: what is wrong with it, one line.
    """

    def __init__(self, path: str | os.PathLike | None, problem: str):
        self.path = str(path) if path is not None else ""
        self.problem = " ".join(str(problem).split())  # always one line
        super().__init__(f"{self.path}: {self.problem}" if self.path else self.problem)
