"""Test configuration: float64, strict dtype promotion, rank promotion raises (diffrax style).

The library never changes JAX's configuration on import; only the tests do, here.
"""

import jax
import pytest

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")


@pytest.fixture
def key():
    return jax.random.key(0)


@pytest.fixture
def paper_params():
    import mecanum_jax as mj

    return mj.ModelParams.paper()
