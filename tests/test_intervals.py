"""The fit's intervals with the model right: they cover on short logs (the noise model's
covariance, ``identification._noise_scores``), widen where the residuals exceed the noise, and the
verdict says so. The coverage sweep over 20 seeds is a benchmark (``benchmarks/coverage.py``)."""

import numpy as np
import pytest

import identification as idf
from identification import _uncertainty
from mecanum_jax.logs import Sensor

TARGETS = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")


def _covers(r):
    est = {**r.params, **r.combinations}
    return {n: est[n].covers_truth() for n in TARGETS}


@pytest.mark.parametrize("seed", [4, 17])
def test_short_log_intervals_cover(seed):
    """3 s rolling logs (3 windows) at the realistic noise: every target's truth inside its 95%
    interval. With the earlier autocorrelation-inflated intervals A, B, C and f were all outside
    on both seeds (2.5-4x too narrow)."""
    log = idf.synthetic_log(duration=3.0, model="rolling", sensor=Sensor.realistic(), seed=seed)
    r = idf.fit(log)
    assert r.fit["covariance_method"].startswith("noise model")
    assert all(_covers(r).values()), _covers(r)
    # the effort noise's response dominates the naive white-noise intervals
    assert max(r.fit["interval_inflation"].values()) > 4


def _toy(W=3, n=40, P=2, nx=1, seed=0):
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(W, n, P + nx))
    r = rng.normal(size=(W, n))
    return r, J


def test_noise_model_covariance_is_the_sandwich():
    """With an effort-noise meat M, the covariance is S^-1 (S + M) S^-1 (the weak prior aside)."""
    r, J = _toy()
    P = 2
    M = np.array([[30.0, 5.0], [5.0, 20.0]])
    cv = _uncertainty.covariance(r, J, np.zeros(3), P, effort_meat=lambda Jt: M)
    S = np.einsum("wnp,wnq->pq", cv.profiled, cv.profiled)
    Sinv = np.linalg.inv(S)
    want = Sinv @ (S + M) @ Sinv
    np.testing.assert_allclose(np.diag(cv.cov), np.maximum(np.diag(want), np.diag(cv.cov_naive)), rtol=1e-3)
    assert cv.method.startswith("noise model")


def test_excess_widens_and_the_verdict_says_so():
    """Residuals twice what the noise explains: variances x4 and the verdict's note."""
    r, J = _toy()
    M = np.eye(2) * 50.0
    one = _uncertainty.covariance(r, J, np.zeros(3), 2, effort_meat=lambda Jt: M)
    two = _uncertainty.covariance(r, J, np.zeros(3), 2, effort_meat=lambda Jt: M, excess=2.0)
    np.testing.assert_allclose(np.diag(two.cov), 4 * np.diag(one.cov), rtol=1e-9)
    assert _uncertainty.model_error_note(one) == []
    assert two.widened and "intervals widened x2" in _uncertainty.model_error_note(two)[0]
    assert "carry model error" in _uncertainty.model_error_note(two)[0]


def test_many_windows_keep_the_cluster_robust_covariance():
    """With enough windows the cluster-robust (CR3) covariance is reported (the noise model is
    not asked for: no program to compile), and the verdict's note says the residuals' excess."""
    r, J = _toy(W=20)

    def never(Jt):
        raise AssertionError("the noise model was computed")

    cv = _uncertainty.covariance(r, J, np.zeros(20), 2, effort_meat=never, excess=1.5)
    assert cv.method.startswith("cluster-robust") and cv.t_dof == 19 and not cv.widened
    assert "are 1.5 x what" in _uncertainty.model_error_note(cv)[0]


def test_short_log_with_model_error_widens_and_says_so():
    """A 3 s log with a 5 ms effort delay the fit lacks: residuals about 3x what the noise
    explains; the intervals widen by that factor and the verdict says the numbers carry model
    error. A noise-free log of the model gets no such line."""
    log = idf.synthetic_log(duration=3.0, model="rolling", sensor=Sensor.realistic(), seed=0, effort_delay=0.005)
    r = idf.fit(log)
    ratio = r.fit["residual_vs_expected"]
    assert ratio > 2
    assert f"x{ratio:.2g}" in r.fit["covariance_method"]
    assert any(v.startswith(f"intervals widened x{ratio:.2g}") and "model error" in v for v in r.verdict)
    clean = idf.fit(idf.synthetic_log(duration=3.0, model="rolling", sensor=Sensor(), seed=0))
    assert not any("model error" in v for v in clean.verdict)
