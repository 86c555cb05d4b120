"""Former home of the read flags, ``simulate`` and ``log-info``; kept so ``cli/_identify.py``
imports keep working: the read flags live in ``cli/_read_flags.py``, ``simulate`` in
``cli/_simulate.py``, ``log-info`` in ``cli/_log_info.py``."""

from mecanum_jax.cli._read_flags import add_read_arguments as add_read_arguments
from mecanum_jax.cli._read_flags import read_options as read_options
