"""Gradient checks for users' pipelines: ``check_param_grads`` in scaled (log) coordinates.

``jax.test_util.check_grads`` moves every argument by the same absolute step. A, B, C are of
order 1e-4 to 1e-3 kg m^2, so a raw step of 1e-5 is a change of several percent and the check
fails for the wrong reason. Here each parameter is written ``p_i exp(s_i)`` and the check runs
in ``s`` around zero: O(1) coordinates, the same ones identification optimises in.

Example (in a pytest test)::

    from mecanum_jax.testing import check_param_grads
    check_param_grads(lambda p: my_loss(p), mj.ModelParams.paper())
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
from jax.test_util import check_grads

from ._checks import check_choice


def check_param_grads(
    fn: Callable[[Any], Any], params: Any, *, fields: Sequence[str] | None = None, order: int = 1,
    modes: Sequence[str] = ("fwd", "rev"), eps: float | None = None, atol=None, rtol=None,
) -> None:
    """Check the derivatives of ``fn(params)`` against central differences in log coordinates.

    Args:
        fn: function of a parameter pytree (e.g. ``ModelParams``) returning arrays.
        params: the point to check at; every checked leaf must be non-zero.
        fields: dataclass fields to perturb (default: all leaves). Others stay fixed.
        order: highest order of derivatives checked (1 or 2), as ``jax.test_util.check_grads``.
        modes: ``"fwd"`` and/or ``"rev"``: forward and reverse mode.
        atol: absolute tolerance (default: ``check_grads``'s for the dtype).
        rtol: relative tolerance (default: ``check_grads``'s for the dtype).
        eps: step in log coordinates (default: cube root of the dtype's resolution).

    Raises:
        AssertionError: the derivatives disagree with finite differences.
        OptionError: a name in ``fields`` that is not a field of ``params``.
    """
    if fields is not None:
        names = tuple(f.name for f in dataclasses.fields(params))
        for f in fields:
            check_choice("fields", f, names)
    leaves = jax.tree.leaves(params)
    dtype = jnp.result_type(*leaves) if leaves else jnp.float32
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.zeros(()).dtype
    if eps is None:
        eps = float(jnp.finfo(dtype).resolution) ** (1.0 / 3.0)
    if fields is None:
        zeros = jax.tree.map(lambda v: jnp.zeros_like(jnp.asarray(v, dtype)), params)
    else:
        zeros = {f: jnp.zeros_like(jnp.asarray(getattr(params, f), dtype)) for f in fields}

    def scaled(log_scale):
        if fields is None:
            return fn(jax.tree.map(lambda v, s: v * jnp.exp(s), params, log_scale))
        changes = {f: getattr(params, f) * jnp.exp(s) for f, s in log_scale.items()}
        return fn(dataclasses.replace(params, **changes))

    check_grads(scaled, (zeros,), order=order, modes=tuple(modes), eps=eps, atol=atol, rtol=rtol)

