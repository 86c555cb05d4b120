"""The CLI's persistent compilation cache (mecanum_jax/cli/_cache.py): a second process loads
what the first compiled; the flag and the environment variable turn it off or move it."""

import os
import subprocess
import sys

import pytest
from helpers import without_run_cache

from mecanum_jax import _trace_cache
from mecanum_jax.cli import _cache

ARGS = ["montecarlo", "--robots", "3", "--duration", "0.01", "--dt", "1e-3", "--no-plots",
        "--no-progress", "--cpu-devices", "1", "--chunk-size", "3"]


def _run(tmp_path, cache, out, *extra):
    env = without_run_cache({k: v for k, v in os.environ.items() if k != "XLA_FLAGS"})
    env |= {"JAX_PLATFORMS": "cpu", "JAX_LOG_COMPILES": "1", "MECANUM_JAX_CACHE": str(cache)}
    argv = [sys.executable, "-c", "import sys; from mecanum_jax.cli import main; sys.exit(main())",
            *extra, *ARGS, "--out", str(tmp_path / out)]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return r.stderr


@pytest.mark.slow  # two processes that each start JAX, about 20 s
def test_a_second_process_loads_the_rollout_from_the_cache(tmp_path):
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache, "a")
    assert "Persistent compilation cache hit for 'jit__segment_impl'" not in first
    assert any(cache.iterdir())
    second = _run(tmp_path, cache, "b")  # a fresh --out: nothing to resume
    assert "Persistent compilation cache hit for 'jit__segment_impl'" in second, second[-3000:]
    off = _run(tmp_path, cache, "c", "--no-cache")
    assert "Persistent compilation cache hit" not in off


def test_where_the_cache_lives(tmp_path):
    assert _cache.cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "mecanum-jax" / "jax"
    assert _cache.cache_dir({"HOME": "/h"}).parts[-3:] == (".cache", "mecanum-jax", "jax")
    assert _cache.cache_dir({"MECANUM_JAX_CACHE": str(tmp_path / "x")}) == tmp_path / "x"
    for off in ("off", "OFF", "0", "none"):
        assert _cache.cache_dir({"MECANUM_JAX_CACHE": off}) is None


def test_no_cache_is_taken_out_of_argv_anywhere_before_a_double_dash():
    import argparse

    parser = argparse.ArgumentParser()
    argv = _cache.use_cache(parser, ["identify", "--no-cache", "x.mcap", "--", "--no-cache"])
    assert argv == ["identify", "x.mcap", "--", "--no-cache"]
    assert "--no-cache" in parser.format_help()


def test_no_cache_after_the_command_reaches_the_command(tmp_path, capsys):
    from mecanum_jax.cli import main

    rc = main(["paper", "--no-cache", "--dt", "0"])  # parsed, then refused by the command itself
    err = capsys.readouterr().err
    assert rc == 2 and "--no-cache" not in err and "--dt = 0.0: must be finite and > 0" in err, err


def test_tests_leave_the_cache_off():
    import jax

    assert os.environ["MECANUM_JAX_CACHE"] == "off"
    # JAX's compilation cache is the run's temporary folder (tests/conftest.py), never the user's
    run = os.environ.get("MECANUM_TEST_JAX_CACHE", "off")
    assert jax.config.jax_compilation_cache_dir in ((None, "") if run == "off" else (run,))
    user = _cache.cache_dir({**os.environ, "MECANUM_JAX_CACHE": ""})
    assert jax.config.jax_compilation_cache_dir != str(user)


def test_use_cache_turns_jax_cache_on_in_the_folder(tmp_path, monkeypatch):
    import argparse

    import jax

    monkeypatch.setenv("MECANUM_JAX_CACHE", str(tmp_path / "c"))
    before = {k: getattr(jax.config, k) for k in ("jax_compilation_cache_dir", "jax_compilation_cache_max_size",
                                                   "jax_persistent_cache_min_compile_time_secs")}
    try:
        _cache.use_cache(argparse.ArgumentParser(), ["paper"])
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "c") and (tmp_path / "c").is_dir()
        assert jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
        assert jax.config.jax_compilation_cache_max_size == _cache.MAX_BYTES  # bounded: locked
    finally:  # back to the run's cache (tests/conftest.py), and no trace cache
        for k, v in before.items():
            jax.config.update(k, v)
        _trace_cache.set_directory(None)
