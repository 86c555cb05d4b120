"""Test configuration: float64 everywhere (the library never changes JAX's configuration on
import; only the tests do, here).

Rank promotion is left at JAX's default: the kernels deliberately broadcast per-robot (B,)
parameters against (4, B) wheel arrays in the structure-of-arrays batch layout.
"""

import jax
import pytest

jax.config.update("jax_enable_x64", True)


@pytest.fixture
def key():
    return jax.random.key(0)


@pytest.fixture
def paper_params():
    import mecanum_jax as mj

    return mj.ModelParams.paper()
