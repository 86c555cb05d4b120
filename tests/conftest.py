"""Test configuration: float64 everywhere (the library never changes JAX's configuration on
import; only the tests do, here).

Rank promotion is left at JAX's default: the kernels deliberately broadcast per-robot (B,)
parameters against (4, B) wheel arrays in the structure-of-arrays batch layout.
"""

import os

import jax
import pytest

jax.config.update("jax_enable_x64", True)
# tests that call the CLI's main() in this process (and the processes they start) leave JAX's
# persistent compilation cache off; a test about the cache sets MECANUM_JAX_CACHE itself
os.environ["MECANUM_JAX_CACHE"] = "off"


@pytest.fixture
def key():
    return jax.random.key(0)


@pytest.fixture
def paper_params():
    import mecanum_jax as mj

    return mj.ModelParams.paper()
