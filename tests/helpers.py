"""Shared test helpers (diffrax ``test/helpers.py`` style)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax.logs import Sensor


def tree_allclose(a, b, rtol=1e-10, atol=1e-12) -> bool:
    la, ta = jax.tree.flatten(a)
    lb, tb = jax.tree.flatten(b)
    if ta != tb:
        return False
    return all(np.allclose(np.asarray(x), np.asarray(y), rtol=rtol, atol=atol) for x, y in zip(la, lb, strict=True))


def random_physical(key) -> mj.PhysicalParams:
    """Random positive physical parameters and geometry around the paper's robot."""
    names = [f.name for f in dataclasses.fields(mj.PhysicalParams) if f.name != "g"]  # g stays 9.81
    u = jax.random.uniform(key, (len(names),), minval=0.5, maxval=2.0)
    base = mj.PhysicalParams.paper()
    return mj.PhysicalParams(**{n: getattr(base, n) * u[i] for i, n in enumerate(names)})


def random_model(key) -> mj.ModelParams:
    return random_physical(key).to_model()


def log_scaled(p, log_scale):
    """Parameters scaled by exp(log_scale), field by field (O(1) coordinates for check_grads)."""
    return jax.tree.map(lambda v, s: v * jnp.exp(s), p, log_scale)


def zeros_like_tree(p):
    return jax.tree.map(lambda v: jnp.zeros_like(jnp.asarray(v, dtype=float)), p)


def failing_run(exc):
    """A subcommand ``run(args)`` that raises ``exc`` (to test the command's top level)."""

    def run(args):
        raise exc

    return run


def without_run_cache(env: dict) -> dict:
    """``env`` without the run's compilation cache (``tests/conftest.py``), for a subprocess
    that must compile its programs itself (one that reads XLA's dumps, or tests a cache)."""
    return {k: v for k, v in env.items()
            if not (k.startswith("JAX_COMPILATION_CACHE") or k.startswith("JAX_PERSISTENT_CACHE"))}


def run_xla_flags(*extra: str) -> str:
    """The run's ``XLA_FLAGS`` (``tests/conftest.py``: cheaper compilation) without a
    ``--xla_force_host_platform_device_count``, plus ``extra``: for a subprocess that sets its own
    devices and should still compile as cheaply as the run."""
    import os

    kept = [f for f in os.environ.get("XLA_FLAGS", "").split()
            if not f.startswith("--xla_force_host_platform_device_count")]
    return " ".join([*kept, *extra])


def user_xla_env(env: dict) -> dict:
    """``env`` without the test run's cheaper XLA flags (``tests/conftest.py``) and without the
    run's compilation cache: for a subprocess whose results must be bit for bit those of a
    user's process (the shipped data's generator)."""
    from conftest import TEST_XLA_FLAGS

    env = without_run_cache(env)
    kept = [f for f in env.get("XLA_FLAGS", "").split() if f.split("=")[0] not in TEST_XLA_FLAGS]
    if kept:
        env["XLA_FLAGS"] = " ".join(kept)
    else:
        env.pop("XLA_FLAGS", None)
    return env


# A noisier sensor than ``Sensor.realistic()`` (5x its rate noise, twice its stamp jitter): the
# level the identification tests were tuned at, so that their margins are tested under
# noise a cheap robot may well have.
NOISY = Sensor(ticks_per_rev=4096, velocity_std=0.05, effort_rel=0.02, stamp_jitter=2e-4)
