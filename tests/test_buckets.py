"""Shape buckets: a log of another duration compiles nothing new, and padding changes no result.

``identification._solver`` runs the Levenberg-Marquardt iteration chunk by chunk of windows, the
chunk size taken from a geometric series and reused across fits; padding windows carry no data.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

import identification as idf
from identification import _fit, _regression, _solver

RTOL = 1e-9  # padding changes only the order of additions (rounding, ~1e-15), amplified by LM
RATE = 100.0  # Hz: small logs, the same programs


def _log(duration: float, seed: int):
    return idf.synthetic_log(duration=duration, rate=RATE, seed=seed, noise=idf.SensorNoise.realistic())


class _Compiles:
    """Counts XLA compilations (JAX's ``/jax/core/compile/backend_compile_duration`` event)."""

    def __init__(self):
        self.n = 0
        self.on = False
        jax.monitoring.register_event_duration_secs_listener(self._event)

    def _event(self, event, duration, **kwargs):
        if self.on and event == "/jax/core/compile/backend_compile_duration":
            self.n += 1


@pytest.fixture(scope="module")
def fits():
    """A 9 s log fitted first, then logs of 5 s and 18 s (half and twice), compiles counted."""
    _solver._USED.clear()
    logs = {d: _log(d, s) for d, s in ((9.0, 1), (5.0, 2), (18.0, 5))}  # seeds: same substeps
    compiles = _Compiles()
    first = idf.fit(logs[9.0])
    traces = _solver.TRACES["ne"]
    compiles.on = True
    with jax.log_compiles(True):
        later = {d: idf.fit(logs[d]) for d in (5.0, 18.0)}
    compiles.on = False
    return logs, first, later, compiles.n, _solver.TRACES["ne"] - traces


def test_another_duration_compiles_nothing_new(fits):
    _, first, later, n_compiles, n_traces = fits
    assert first.fit["windows"] == 9
    assert [later[d].fit["windows"] for d in (5.0, 18.0)] == [5, 18]
    assert n_compiles == 0 and n_traces == 0


def _values(res) -> dict[str, float]:
    out = {}
    for group in (res.params, res.combinations):
        for k, e in group.items():
            out[f"{k}.value"] = e.value
            if e.std is not None:
                out[f"{k}.std"] = e.std
    f = res.fit
    for k in ("rms_rate_error", "noise_std", "residual_vs_expected", "residual_variance_ratio",
              "residual_autocorrelation", "effort_noise_response", "r2"):
        out[k] = f[k]
    out.update({f"cov{i}": v for i, v in enumerate(np.ravel(res.covariance))})
    return out


def test_padded_fit_equals_unpadded(fits, monkeypatch):
    """The 5 s log ran in one chunk of 10 windows (5 of them padding); unpadded: a chunk of 5."""
    logs, _, later, _, _ = fits
    monkeypatch.setattr(_fit, "choose_chunk", lambda W, *a: W)
    plain = idf.fit(logs[5.0])
    padded = later[5.0]
    assert plain.fit["iterations"] == padded.fit["iterations"]
    assert plain.fit["covariance_method"] == padded.fit["covariance_method"]
    a, b = _values(padded), _values(plain)
    assert a.keys() == b.keys()
    for k in b:
        assert a[k] == pytest.approx(b[k], rel=RTOL, abs=1e-300), k


def test_chunk_choice():
    spec = _solver.Spec("paper", ("A", "B", "C", "Nf"), ("kt",), "zoh", 3, 20)
    _solver._USED.pop(_solver._structure(spec, 1, 1), None)
    assert _solver.choose_chunk(17, spec, 1, 1) == 20  # nothing compiled: one chunk, own bucket
    _solver._USED[_solver._structure(spec, 1, 1)] = {20}
    assert _solver.choose_chunk(9, spec, 1, 1) == 20  # half: one chunk of the earlier size
    assert _solver.choose_chunk(34, spec, 1, 1) == 20  # twice: two chunks of it
    assert _solver.choose_chunk(7, spec, 1, 1) == 7  # under 1 / MAX_PADDING: its own size
    assert _solver.choose_chunk(90, spec, 1, 1) == 91  # over MAX_CHUNKS chunks: its own size
    assert _solver.choose_chunk(9, spec, 2, 1) == 10  # another structure (two groups)
    own = [next(c for c in _solver.SIZES if c >= w) / w for w in range(4, 3000)]
    assert max(own) <= _solver.BUCKET_RATIO  # padding in one chunk at most 19%


def test_regression_rows_in_blocks():
    rng = np.random.default_rng(0)
    T = _regression.ROWS + 37
    dphi, ddphi = rng.normal(size=(T, 4)), rng.normal(size=(T, 4))
    geo = np.array([0.05, 0.01, 0.2, 0.15])
    with jax.enable_x64(True):
        whole = _regression._rows(*jax.device_put((geo, np.asarray(10.0), dphi, ddphi)), model="rolling")
        blocks = _regression._rows_blocked(geo, np.asarray(10.0), dphi, ddphi, "rolling")
    for a, b in zip(blocks, whole, strict=True):
        np.testing.assert_allclose(a, np.asarray(b), rtol=1e-14, atol=1e-14)


def test_trace_cache_stored(tmp_path):
    from mecanum_jax import _trace_cache as tc

    @tc.cached_jit
    def f(x):
        return 2 * x

    tc.set_directory(tmp_path)
    try:
        spec = jax.ShapeDtypeStruct((3,), np.float32)
        assert not f.stored(spec)
        f(np.ones(3, np.float32))
        assert f.stored(spec) and not f.stored(jax.ShapeDtypeStruct((4,), np.float32))
    finally:
        tc.set_directory(None)
    assert not f.stored(spec)  # cache off


@pytest.mark.slow  # three command-line processes (simulate, two identify), about 1-2 min
def test_cli_second_log_of_another_duration_compiles_nothing(tmp_path):
    """The fast twin is ``test_another_duration_compiles_nothing_new`` (one process, no cache)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env |= {"JAX_PLATFORMS": "cpu", "MECANUM_JAX_CACHE": str(tmp_path / "cache")}
    cli = [sys.executable, "-c", "import sys; from mecanum_jax.cli import main; sys.exit(main())"]
    for d in (20, 11):
        subprocess.run(cli + ["simulate", "--duration", str(d), "--noise", "realistic", "--out",
                              str(tmp_path / f"{d}.mcap")], check=True, env=env, capture_output=True)
    runs = {}
    for d in (20, 11):
        r = subprocess.run(cli + ["identify", str(tmp_path / f"{d}.mcap"), "--no-progress"],
                           env=env | {"JAX_LOG_COMPILES": "1"}, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[-3000:]
        runs[d] = r.stderr
    assert "Finished tracing _ne_batched" in runs[20]
    second = runs[11]
    assert "Finished tracing _ne_batched" not in second  # the trace came from the cache
    n_compiling = second.count("Compiling jit")
    assert n_compiling > 0 and second.count("Persistent compilation cache hit") == n_compiling
