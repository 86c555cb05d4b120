"""``python -m mecanum_jax.cli``: the ``mecanum-jax`` command."""

from . import main

raise SystemExit(main())
