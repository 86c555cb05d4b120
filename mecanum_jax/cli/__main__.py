"""``python -m mecanum_jax.cli``: the ``mecanum-jax`` command."""

from . import console

console()
