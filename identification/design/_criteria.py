"""The design criteria: what the optimiser minimises, from the targets' covariance.

A table, one ``Criterion`` per name: the name ``DesignOptions.criterion`` and
``mecanum-jax excite --criterion`` take, a one-line description, and the function of
``cov_t``, the targets' covariance in log coordinates (relative variances on its diagonal,
``_information.target_covariance``), that the optimiser minimises. Adding a criterion is one
entry of ``TABLE`` and its test; ``CRITERIA`` (its names) follows.

The functions import JAX when first called, so that the names load without it (the CLI
lists them).
"""

from __future__ import annotations

import collections

from mecanum_jax import OptionError

SMOOTH_MAX_ORDER = 16  # 'worst-std': the p of the p-norm standing in for the largest std

Criterion = collections.namedtuple("Criterion", ("name", "description", "value"))
Criterion.__doc__ = """One design criterion (a ``collections.namedtuple``: it loads without ``typing``).

Attributes:
    name: what ``DesignOptions.criterion`` calls it.
    description: what it minimises, in one line.
    value: ``cov_t`` (n, n) -> the scalar minimised.
"""


def d_optimal(cov_t):
    """``log det cov_t``: minus the log-det of the targets' information, the nuisance profiled
    out (D-optimal design)."""
    import jax.numpy as jnp

    _, logdet = jnp.linalg.slogdet(cov_t)
    return logdet


def worst_std(cov_t):
    """The log of a smooth maximum of the targets' relative standard deviations: their
    ``SMOOTH_MAX_ORDER``-norm, between the largest and ``n^(1/16)`` times it."""
    import jax.numpy as jnp

    sd = jnp.sqrt(jnp.diag(cov_t))
    return jnp.log(jnp.sum(sd**SMOOTH_MAX_ORDER) ** (1.0 / SMOOTH_MAX_ORDER))


TABLE: dict[str, Criterion] = {c.name: c for c in (
    Criterion("d-optimal", "maximise the log-determinant of the targets' Fisher information in "
              "log-parameter coordinates, the nuisance parameters profiled out", d_optimal),
    Criterion("worst-std", "minimise the largest relative standard deviation of a target "
              f"(a smooth maximum: the {SMOOTH_MAX_ORDER}-norm)", worst_std),
)}

CRITERIA = tuple(TABLE)  # the criteria's names (public: identification.design.CRITERIA)


def lookup(name: str) -> Criterion:
    """The criterion called ``name``.

    Raises:
        OptionError: no criterion has that name (the message names the choices).
    """
    try:
        return TABLE[name]
    except (KeyError, TypeError):
        raise OptionError("criterion", name, "must be one of " + ", ".join(map(repr, CRITERIA))) from None


def criterion(cov_t, name: str):
    """The value of the criterion ``name`` at the targets' covariance ``cov_t`` (minimised)."""
    return lookup(name).value(cov_t)
