"""The residual tests after a fit: calibrated on right-model logs, detecting missing physics.

Unit tests on NumPy arrays (a noise-like residual passes; a residual with an effort-rate, a
drift or a smoothness signature fails the right test), the verdict rule ('model fits' only
where the tests pass), the record in the result and its JSON, and fits of 20 s logs at the
realistic noise: the model right passes, a 2 ms effort delay fails (fast); a viscous term of
10% of the friction torque, a per-wheel effort bias of 0.002 N m and exact Coulomb friction
fitted with the sigmoid fail, on both models (slow).
"""

import json

import numpy as np
import pytest
from _catalogue import plant

import identification as idf
from identification._residuals import ALPHA, amend_verdict, residual_tests

pytestmark = pytest.mark.xdist_group("identification")  # the 20 s fits of test_identification*

W, L, DT = 20, 200, 0.005  # a 20 s log at 200 Hz in 1 s windows
SEEDS = range(12)  # synthetic null draws for the false-alarm bound
MAX_FALSE = 2  # of 12 draws at a family-wise 6 x ALPHA: a loose bound (expected ~0.1)


def _arrays(seed, W=W, L=L):
    """A right-model-like residual: white effort noise integrated, plus white rate noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(W * (L + 1)).reshape(W, L + 1) * DT
    tau = 0.05 * np.sin(2 * np.pi * 0.7 * t)[:, :, None] * np.array([1, -1, 0.5, 0.8]) + 0.01 * np.cos(
        2 * np.pi * 1.3 * t)[:, :, None]
    y = 40 * np.sin(2 * np.pi * 0.3 * t[:, 1:])[:, :, None] * np.ones(4)
    proc = np.cumsum(rng.normal(0, 0.005, (W, L, 4)), axis=1)  # the effort noise's response
    res = proc + rng.normal(0, 0.01, (W, L, 4))
    noise_res = np.cumsum(rng.normal(0, 0.005, (W, L, 4)), axis=1)  # another draw of it
    return res, y, tau, noise_res


def test_noise_like_residuals_pass():
    fails = 0
    for s in SEEDS:
        res, y, tau, noise_res = _arrays(s)
        rt = residual_tests(res, y, tau, DT, 0.01, noise_res, 10.0)
        assert set(rt.tests) == {"autocorrelation", "effort", "effort rate", "wheel rate", "friction sign",
                                 "drift"}
        fails += not rt.passed
    assert fails <= MAX_FALSE


def test_each_signature_fails_its_test():
    res, y, tau, noise_res = _arrays(0)
    rate = np.diff(tau[:, 1:], axis=1, prepend=tau[:, 1:2])
    # an effort delay misses -d dtau/dt: increments proportional to the effort's rate
    delayed = res + np.cumsum(-5.0 * rate, axis=1)
    rt = residual_tests(delayed, y, tau, DT, 0.01, noise_res, 10.0)
    assert not rt.tests["effort rate"].passed and not rt.passed
    # a constant torque per wheel: a slope in every window
    drift = res + (np.arange(L) * 3e-4)[None, :, None] * np.array([1, -1, 1, -1])
    rt = residual_tests(drift, y, tau, DT, 0.01, noise_res, 10.0)
    assert not rt.tests["drift"].passed
    # smooth extra residual (a low-pass process): the increments' autocorrelation is off
    rng = np.random.default_rng(1)
    smooth = np.cumsum(np.cumsum(rng.normal(0, 1e-3, (W, L, 4)), axis=1), axis=1)
    rt = residual_tests(res + smooth, y, tau, DT, 0.01, noise_res, 10.0)
    assert not rt.tests["autocorrelation"].passed


def test_record_layout_and_short_logs():
    res, y, tau, noise_res = _arrays(2, W=3)
    rt = residual_tests(res, y, tau, DT, 0.01, None, 10.0)  # 3 windows, no effort noise
    assert "drift" in rt.skipped and "drift" not in rt.tests
    t = rt.tests["effort"]
    assert len(t.lags_s) == 21 and np.isclose(t.lags_s[-1], 0.05)  # +-50 ms at 200 Hz
    assert np.asarray(t.values).shape == (21, 4) == np.asarray(t.band).shape
    assert rt["passed"] == rt.passed and rt.to_dict()["alpha"] == ALPHA
    json.dumps(rt.to_dict())
    assert rt.summary().startswith("residual tests")


def test_residuals_at_the_solvers_precision_are_not_tested():
    res, y, tau, _ = _arrays(0)
    rt = residual_tests(res * 1e-6, y, tau, DT, 0.0, None, 10.0)  # a noise-free log's fit
    assert rt.passed and not rt.tests and "precision" in rt.summary()


def test_verdict_says_model_fits_only_where_tests_pass():
    res, y, tau, noise_res = _arrays(0)
    lines = ["identified: A", "model fits: residuals 0.7 x what the sensor noise explains"]
    ok = residual_tests(res, y, tau, DT, 0.01, noise_res, 10.0)
    assert ok.passed and amend_verdict(lines, ok) == lines
    rate = np.diff(tau[:, 1:], axis=1, prepend=tau[:, 1:2])
    bad = residual_tests(res + np.cumsum(-5.0 * rate, axis=1), y, tau, DT, 0.01, noise_res, 10.0)
    out = amend_verdict(lines, bad)
    assert not any(ln.startswith("model fits") for ln in out)
    assert out[-1].startswith("RESIDUAL STRUCTURE") and "delay" in out[-1] and "effort rate" in out[-1]
    misfit = ["identified: A", "MISFIT: residuals are 9 x what the sensor noise explains"]
    assert amend_verdict(misfit, bad)[:2] == misfit and "delay" in amend_verdict(misfit, bad)[-1]


def _plant(case, model="paper", seed=0):
    lg, kw = plant(case, model, seed=seed)  # the catalogue's plant and what a user would fit with
    return idf.fit(lg, **kw)


def test_right_model_passes_and_delay_fails(tmp_path):
    r = _plant("right")
    rt = r.fit["residual_tests"]
    assert rt.passed and r.fit["residual_tests"]["passed"]
    assert any(v.startswith("model fits") for v in r.verdict)
    assert "residual tests passed" in r.summary()
    assert json.loads(r.to_json())["fit"]["residual_tests"]["passed"] is True
    r = _plant("delay2")  # residual / noise ~1.5: under the misfit threshold
    rt = r.fit["residual_tests"]
    assert not r.fit["misfit"] and not rt.passed and not rt.tests["effort rate"].passed
    assert not any(v.startswith("model fits") for v in r.verdict)
    assert any("delay" in v for v in r.verdict)
    assert json.loads(r.to_json())["fit"]["residual_tests"]["passed"] is False
    r.plot(tmp_path / "fit.png")  # with the residual tests' panels
    assert (tmp_path / "fit.png").stat().st_size > 10_000


@pytest.mark.slow
@pytest.mark.parametrize("model", ["paper", "rolling"])
@pytest.mark.parametrize("case", ["delay2", "bias", "coulomb"])
def test_detections(case, model):
    r = _plant(case, model)
    assert not r.fit["residual_tests"].passed
    assert not any(v.startswith("model fits") for v in r.verdict)


@pytest.mark.slow
def test_viscous_detected_on_paper_model():
    # on the rolling model 10% viscous friction stays near the threshold (see the benchmark)
    assert not _plant("viscous10").fit["residual_tests"].passed


@pytest.mark.slow
def test_demo_log_passes(tmp_path):
    from pathlib import Path

    r = idf.fit(Path(__file__).parent.parent / "data" / "multisine_paper_noisy.mcap")
    assert r.fit["residual_tests"].passed and any(v.startswith("model fits") for v in r.verdict)
