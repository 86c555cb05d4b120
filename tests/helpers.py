"""Shared test helpers (diffrax ``test/helpers.py`` style)."""

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj


def tree_allclose(a, b, rtol=1e-10, atol=1e-12) -> bool:
    la, ta = jax.tree.flatten(a)
    lb, tb = jax.tree.flatten(b)
    if ta != tb:
        return False
    return all(np.allclose(np.asarray(x), np.asarray(y), rtol=rtol, atol=atol) for x, y in zip(la, lb, strict=True))


def random_physical(key) -> mj.PhysicalParams:
    """Random positive physical parameters and geometry around the paper's robot."""
    u = jax.random.uniform(key, (10,), minval=0.5, maxval=2.0)
    base = mj.PhysicalParams.paper()
    names = ["m_p", "m_k", "I_k", "I_pzp", "I_kzp", "f", "R", "r", "sx", "sy"]
    return mj.PhysicalParams(**{n: getattr(base, n) * u[i] for i, n in enumerate(names)})


def random_model(key) -> mj.ModelParams:
    return random_physical(key).to_model()


def log_scaled(p, log_scale):
    """Parameters scaled by exp(log_scale), field by field (O(1) coordinates for check_grads)."""
    return jax.tree.map(lambda v, s: v * jnp.exp(s), p, log_scale)


def zeros_like_tree(p):
    return jax.tree.map(lambda v: jnp.zeros_like(jnp.asarray(v, dtype=float)), p)
