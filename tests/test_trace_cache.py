"""Traced programs kept on disk (mecanum_jax/_trace_cache.py): a second process loads the trace
instead of tracing again, and gets the same numbers; a damaged, foreign or unwritable cache
costs a trace, never a wrong answer."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import without_run_cache
from jax import export

from mecanum_jax import _trace_cache as tc

DATA = os.path.join(os.path.dirname(__file__), "..", "data", "multisine_paper_noisy.mcap")


@pytest.fixture
def folder(tmp_path):
    tc.set_directory(tmp_path / "traces")
    yield tmp_path / "traces"
    tc.set_directory(None)


def _f(x, y, *, n):
    TRACED.append(n)
    return jnp.sin(x) * n + jax.lax.fori_loop(0, n, lambda i, c: c + y, jnp.zeros_like(y))


TRACED: list = []


def _fresh():
    """What a new process sees: a new cached_jit object (empty memo) over the same folder."""
    return tc.cached_jit(_f, static_argnames=("n",))


def test_a_new_process_loads_the_trace_instead_of_tracing(folder, monkeypatch):
    x, y = jnp.arange(3.0), jnp.ones(3)
    TRACED.clear()
    want = jax.jit(_f, static_argnames="n")(x, y, n=4)
    first = _fresh()(x, y, n=4)
    assert len(list(folder.glob("*" + tc.SUFFIX))) == 1
    np.testing.assert_array_equal(first, want)

    def no_export(*a, **k):
        raise AssertionError("traced again")

    monkeypatch.setattr(export, "export", no_export)
    TRACED.clear()
    second = _fresh()(x, y, n=4)
    assert TRACED == []  # loaded from disk
    np.testing.assert_array_equal(second, first)


def test_the_key_covers_shapes_dtypes_and_static_arguments(folder):
    f = _fresh()
    f(jnp.arange(3.0), jnp.ones(3), n=2)
    f(jnp.arange(4.0), jnp.ones(4), n=2)
    f(jnp.arange(4.0), jnp.ones(4), n=3)
    f(jnp.arange(4.0, dtype=jnp.float32), jnp.ones(4, jnp.float32), n=3)
    assert len(list(folder.glob("*" + tc.SUFFIX))) == 4
    out = _fresh()(jnp.arange(4.0, dtype=jnp.float32), jnp.ones(4, jnp.float32), n=3)
    assert out.dtype == jnp.float32


def test_the_key_covers_the_source(folder, monkeypatch):
    x = jnp.arange(3.0)
    _fresh()(x, x, n=2)
    monkeypatch.setitem(tc._source_hashes, "mecanum_jax", "edited")
    _fresh()(x, x, n=2)
    assert len(list(folder.glob("*" + tc.SUFFIX))) == 2


def test_a_damaged_entry_is_traced_again_and_rewritten(folder):
    x = jnp.arange(3.0)
    want = _fresh()(x, x, n=2)
    (entry,) = folder.glob("*" + tc.SUFFIX)
    entry.write_bytes(b"\x00garbage" * 10)
    TRACED.clear()
    got = _fresh()(x, x, n=2)
    assert TRACED  # traced again
    np.testing.assert_array_equal(got, want)
    assert entry.read_bytes() != b"\x00garbage" * 10


def test_under_a_transformation_it_is_plain_jit(folder):
    f = _fresh()
    x = jnp.arange(3.0)
    g = jax.grad(lambda x: jnp.sum(f(x, x, n=3)))(x)
    np.testing.assert_allclose(g, jnp.cos(x) * 3 + 3)
    v = jax.vmap(lambda x: f(x, x, n=2))(jnp.ones((2, 3)))
    assert v.shape == (2, 3)
    assert list(folder.glob("*" + tc.SUFFIX)) == []  # nothing exported for tracers


def test_off_by_default_and_an_unwritable_folder_costs_nothing_but_time(tmp_path):
    tc.set_directory(None)
    x = jnp.arange(3.0)
    np.testing.assert_array_equal(_fresh()(x, x, n=2), jax.jit(_f, static_argnames="n")(x, x, n=2))
    ro = tmp_path / "ro"
    tc.set_directory(ro)
    try:
        os.chmod(ro, 0o500)
        if os.access(ro, os.W_OK):
            pytest.skip("running as a user who may write anywhere")
        np.testing.assert_array_equal(_fresh()(x, x, n=2), jax.jit(_f, static_argnames="n")(x, x, n=2))
    finally:
        os.chmod(ro, 0o700)
        tc.set_directory(None)


def test_the_folder_is_bounded(folder, monkeypatch):
    f = _fresh()
    for n in range(1, 4):
        f(jnp.arange(3.0), jnp.ones(3), n=n)
    sizes = [p.stat().st_size for p in folder.glob("*" + tc.SUFFIX)]
    monkeypatch.setattr(tc, "MAX_BYTES", max(sizes) + 1)
    f(jnp.arange(3.0), jnp.ones(3), n=7)
    assert len(list(folder.glob("*" + tc.SUFFIX))) == 1  # the newest is kept


def _identify(cache, out):
    env = without_run_cache({k: v for k, v in os.environ.items() if k != "XLA_FLAGS"})
    env |= {"JAX_PLATFORMS": "cpu", "JAX_LOG_COMPILES": "1", "MECANUM_JAX_CACHE": str(cache)}
    argv = [sys.executable, "-c", "import sys; from mecanum_jax.cli import main; sys.exit(main())",
            "identify", DATA, "--no-progress", "--json", str(out)]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads(out.read_text())
    res["fit"].pop("time_s", None)  # the only field that differs between runs
    return r.stderr, res


@pytest.mark.slow  # two identify processes, about 15 s
def test_a_second_identify_does_not_trace_the_fit_again(tmp_path):
    cache = tmp_path / "cache"
    first, a = _identify(cache, tmp_path / "a.json")
    assert "Finished tracing _ne_batched for jit" in first
    assert any((cache / "traces").iterdir())
    second, b = _identify(cache, tmp_path / "b.json")
    assert "Finished tracing _ne_batched for jit" not in second, second[-3000:]
    assert "Finished tracing _lm_accept for jit" not in second
    assert a == b  # the loaded trace gives the first run's numbers
