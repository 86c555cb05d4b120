"""The choices of the fit's options, one tuple each, for [`FitOptions`][identification.FitOptions] and the CLI.

Plain tuples in a module that imports nothing, so that ``mecanum-jax identify --help`` lists
them without loading NumPy or JAX.
"""

INITIALS = ("regression", "given")
"""Where the fit starts (``FitOptions.initial``, ``identify --initial``): the closed-form
regression estimate, or the given ``init``."""

METHODS = ("lm", "lbfgs", "adam")
"""The optimisers of the fit (``FitOptions.method``, ``identify --method``): Levenberg-Marquardt
with the exact Jacobian, optax L-BFGS, optax Adam."""

VISCOUS = ("scalar", "wheel")
"""The viscous-friction terms the fit can add (``FitOptions.viscous``, or None; ``identify
--viscous``): one coefficient b for all wheels, or one per wheel."""
