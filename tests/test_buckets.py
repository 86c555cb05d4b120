"""Shape buckets: a log of another duration compiles nothing new, and padding changes no result.

``identification._solver`` runs the Levenberg-Marquardt iteration chunk by chunk of windows, the
chunk size taken from a geometric series and reused across fits; padding windows carry no data.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest
from helpers import NOISY

import identification as idf
from identification import _fit, _regression, _solver

RTOL = 1e-9  # padding changes only the order of additions (rounding, ~1e-15), amplified by LM
RATE = 100.0  # Hz: small logs, the same programs


def _log(duration: float, seed: int):
    return idf.synthetic_log(duration=duration, rate=RATE, seed=seed, sensor=NOISY)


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


# --- calibrate, simulate, montecarlo (the other commands) -------------------


def _count_compiles(fn):
    """``fn()`` and the XLA compilations it ran."""
    compiles = _Compiles()
    compiles.on = True
    try:
        with jax.log_compiles(True):
            out = fn()
    finally:
        compiles.on = False
    return out, compiles.n


def _close(a, b, what):
    """Equal to RTOL relative to the array's largest magnitude (samples pass through zero)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape, what
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
    assert np.all(np.abs(a - b) <= RTOL * scale) or np.array_equal(a, b, equal_nan=True), what


@pytest.fixture(scope="module")
def calibrations():
    """A 12 s calibration log (6 windows of 2 s) first, then 7 s and 24 s (3 and 12 windows)."""
    from identification.calibration import _solve
    from identification.calibration._synthetic import calibration_log

    _solve._USED.clear()
    logs = {d: calibration_log(seed=3, duration=d) for d in (12.0, 7.0, 24.0)}
    first = idf.calibrate(logs[12.0])
    later, n = _count_compiles(lambda: {d: idf.calibrate(logs[d]) for d in (7.0, 24.0)})
    return logs, first, later, n


def test_calibrate_another_duration_compiles_nothing_new(calibrations):
    _, first, later, n_compiles = calibrations
    assert first.metrics["windows"] == 6
    assert [later[d].metrics["windows"] for d in (7.0, 24.0)] == [3, 12]
    assert n_compiles == 0


def _calibration_values(res) -> dict[str, float]:
    out = {}
    for k, e in res.params.items():
        out[f"{k}.value"] = e.value
        if e.std is not None:
            out[f"{k}.std"] = e.std
    out.update({f"metrics.{k}": float(v) for k, v in res.metrics.items()
                if isinstance(v, (int, float)) and not isinstance(v, bool)})
    return out


def test_calibrate_padded_equals_unpadded(calibrations, monkeypatch):
    """The 7 s log's 3 windows ran in one chunk of 6 (3 of them padding); unpadded: a chunk of 3."""
    from identification.calibration import _solve

    logs, _, later, _ = calibrations
    monkeypatch.setattr(_solve, "choose_chunk", lambda W, *a: W)
    plain = idf.calibrate(logs[7.0])
    a, b = _calibration_values(later[7.0]), _calibration_values(plain)
    assert a.keys() == b.keys()
    for k in b:
        assert a[k] == pytest.approx(b[k], rel=RTOL, abs=1e-300), k


def test_calibrate_chunk_choice():
    from identification.calibration import _solve

    _solve._USED.clear()
    assert _solve.choose_chunk(10, 100, 320, 7) == 10  # nothing compiled: one chunk, own bucket
    _solve._USED.add((100, 320, bool(jax.config.jax_enable_x64), 10))
    assert _solve.choose_chunk(5, 100, 320, 7) == 10  # half: one chunk of the earlier size
    assert _solve.choose_chunk(20, 100, 320, 7) == 10  # twice: two chunks of it
    assert _solve.choose_chunk(20, 100, 384, 7) == 20  # other capture-sample count: own size
    _solve._USED.clear()


_TRAJ = ("t", "phi", "dphi", "ddphi", "tau", "x_S", "y_S", "beta", "v_body", "v_world")


def _simulated(path, duration, **kw):
    from mecanum_jax.logs import Sensor, simulate_log

    return simulate_log(path, duration=duration, rate=100.0, seed=4, sensor=Sensor.realistic(), **kw)[1]


def test_simulate_another_duration_compiles_nothing_new(tmp_path):
    """12 s (two calls of 1024 samples) after 6 s (one), and 3 s: the same programs."""
    for exc in ("multisine", "chirp"):
        _simulated(tmp_path / f"{exc}_6.mcap", 6.0, excitation=exc)
        trajs, n = _count_compiles(lambda exc=exc: [_simulated(tmp_path / f"{exc}_{d:g}.mcap", d, excitation=exc)
                                                     for d in (3.0, 12.0)])
        assert n == 0, exc
        assert [len(tr.t) for tr in trajs] == [301, 1201]


@pytest.mark.parametrize(("excitation", "model", "hold"), [("multisine", "paper", "zoh"),
                                                           ("paper", "rolling", "linear")])
def test_simulate_padded_equals_unpadded(tmp_path, monkeypatch, excitation, model, hold):
    """Two calls of 1024 sample periods (847 of the second past the end) against one call of
    exactly the log's 1201: every saved sample equal."""
    from mecanum_jax.logs._write import _simulate as _sim

    kw = {"excitation": excitation, "model": model, "hold": hold, "substeps": 2}
    padded = _simulated(tmp_path / "padded.mcap", 12.01, **kw)
    monkeypatch.setattr(_sim, "CHUNK", 1201)
    plain = _simulated(tmp_path / "plain.mcap", 12.01, **kw)
    for f in _TRAJ:
        _close(getattr(padded, f), getattr(plain, f), f)


def _study(duration, **kw):
    import jax.numpy as jnp

    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc
    from mecanum_jax.montecarlo._sampling import parse_spread

    sampler = parse_spread("A=5%,B=10%,C=10%,f=30%", mj.ModelParams.paper())
    return mc.run_study(6, sampler, duration=duration, dt=2e-3, dtype=jnp.float64, chunk_size=6,
                        save=mc.SavePaths(n=3), progress=False, n_boot=10, **kw)


def test_montecarlo_another_duration_compiles_nothing_new():
    """2.5 s (1250 steps: two segments) after 1.5 s (one), and 0.8 s: the same programs."""
    _study(1.5)
    res, n = _count_compiles(lambda: [_study(d) for d in (0.8, 2.5)])
    assert n == 0
    assert [r.paths.shape[0] for r in res] == [201, 251]


def test_montecarlo_segments_equal_one_rollout(monkeypatch):
    """Two segments of 1024 steps (774 of the second past the end) against one ``rollout`` of
    the 1250 steps: every per-robot result and saved pose equal."""
    from mecanum_jax import montecarlo as mc
    from mecanum_jax.montecarlo import _study as study

    padded = _study(2.5, plant=mc.Plant(model="rolling"))

    def plain(p, state0, tau, dt, n_steps, *, n_paths, path_every, **kw):
        return mc.rollout(p, state0, tau, dt, n_steps, save=mc.SavePaths(n_paths, path_every), **kw)

    monkeypatch.setattr(study, "rollout_segments", plain)
    one = _study(2.5, plant=mc.Plant(model="rolling"))
    assert padded.robots.keys() == one.robots.keys()
    for k in one.robots:
        _close(padded.robots[k], one.robots[k], k)
    _close(padded.paths, one.paths, "paths")
    _close(padded.t_paths, one.t_paths, "t_paths")


_TWO_DEVICES = """
import jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp, numpy as np
import mecanum_jax as mj
from mecanum_jax import montecarlo as mc
from mecanum_jax.montecarlo import _segments, _study
from mecanum_jax.montecarlo._sampling import parse_spread

assert len(jax.devices()) == 2
sampler = parse_spread("A=5%,B=10%,C=10%,f=30%", mj.ModelParams.paper())
go = lambda d: mc.run_study(6, sampler, duration=d, dt=2e-3, dtype=jnp.float64, chunk_size=6,
                            save=mc.SavePaths(n=4), progress=False, n_boot=10)
padded = go(2.5)
go(0.8)
n_programs = _segments._segment_jit._cache_size()
def plain(p, state0, tau, dt, n_steps, *, n_paths, path_every, **kw):
    return mc.rollout(p, state0, tau, dt, n_steps, save=mc.SavePaths(n_paths, path_every), **kw)
_study.rollout_segments = plain
one = go(2.5)
pairs = [(padded.robots[k], one.robots[k]) for k in one.robots] + [(padded.paths, one.paths),
                                                                     (padded.t_paths, one.t_paths)]
rel = lambda a, b: float(np.max(np.abs(np.asarray(a, float) - b)) / max(np.max(np.abs(np.asarray(b, float))), 1e-300))
print("programs", n_programs, "worst", max(rel(a, b) for a, b in pairs), "paths", padded.paths.shape)
"""


# a process of its own (two CPU devices): ~7-15 s here, so slow; the fast suite runs the segments
# on two devices in test_montecarlo.py::test_cli_splits_the_host_into_cpu_devices and counts the
# compilations across durations in test_montecarlo_another_duration_compiles_nothing_new
@pytest.mark.slow
def test_montecarlo_segments_on_two_devices():
    """The robots split over two devices: one segment program for a study of two segments and
    one of one (the first call's inputs laid out as the later calls'; two were compiled), and
    the results and poses (robots 0-3: both devices' halves) one ``rollout``'s (bit for bit
    with XLA's default flags; to round-off, ~1e-17, with the test run's cheaper ones)."""
    import os
    import subprocess
    import sys

    from helpers import run_xla_flags

    env = dict(os.environ, JAX_PLATFORMS="cpu", XLA_FLAGS=run_xla_flags("--xla_force_host_platform_device_count=2"))
    r = subprocess.run([sys.executable, "-c", _TWO_DEVICES], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    words = r.stdout.split()
    assert words[:2] == ["programs", "1"] and float(words[3]) <= RTOL, r.stdout
    assert words[5:] == ["(251,", "4,", "3)"], r.stdout
