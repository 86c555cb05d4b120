"""The one exception the log modules raise for bad or unusable input: the core's ``LogError``.

It subclasses ``ValueError`` and [`mecanum_jax.MecanumError`][mecanum_jax.MecanumError], so the ``mecanum-jax``
command prints it as one line and exits with status 2 (traceback only with ``--debug``).
"""

from ..internal import LogError as LogError
