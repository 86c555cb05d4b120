"""The choices of the fit's options, one tuple each, for :class:`FitOptions` and the CLI.

Plain tuples in a module that imports nothing, so that ``mecanum-jax identify --help`` lists
them without loading NumPy or JAX.
"""

INITIALS = ("regression", "given")  # FitOptions.initial, --initial
METHODS = ("lm", "lbfgs", "adam")  # FitOptions.method, --method
VISCOUS = ("scalar", "wheel")  # FitOptions.viscous (or None), --viscous
