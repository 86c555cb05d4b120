"""Slow identification checks: interval coverage over 20 seeds, fleet mode, optax methods."""

import numpy as np
import pytest
from helpers import NOISY

import identification as idf

pytestmark = pytest.mark.slow

SEEDS = 20
MIN_COVERED = 17  # acceptance target: each parameter's 95% interval covers its truth in >= 17 of 20
NOISY_RTOL = 0.02


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_interval_coverage_over_seeds(model):
    names = ("A", "B", "C", "f", "2A+C", "4B+C", "Nf")
    covered = dict.fromkeys(names, 0)
    for s in range(SEEDS):
        log = idf.synthetic_log(duration=12.0, model=model, sensor=NOISY,
                                seed=200 + s)
        r = idf.fit(log)
        est = {**r.params, **r.combinations}
        for k in names:
            e = est[k]
            assert e.identified and abs(e.value - e.truth) < NOISY_RTOL * e.truth, (s, k)
            covered[k] += bool(e.covers_truth())
    assert all(c >= MIN_COVERED for c in covered.values()), covered


def test_fleet_per_log_matches_separate_fits():
    logs = [idf.synthetic_log(duration=6.0, model="paper", sensor=NOISY,
                              seed=300 + s) for s in range(3)]
    fleet = idf.fit(logs, per_log=True, window=0.5)
    assert len(fleet) == 3
    for lg, rf in zip(logs, fleet, strict=True):
        rs = idf.fit(lg, window=0.5)
        for k in ("A", "B", "C", "f"):
            assert rf.params[k].value == pytest.approx(rs.params[k].value, rel=1e-6)
    shared = idf.fit(logs, window=0.5)
    # one shared set is at least as precise as any single log's
    assert shared.params["C"].std < min(r.params["C"].std for r in fleet)
    assert np.isfinite(shared.params["A"].value)


@pytest.mark.parametrize("method", ["lbfgs"])
def test_optax_method_reaches_the_lm_solution(method):
    log = idf.synthetic_log(duration=6.0, model="paper", sensor=NOISY, seed=7)
    lm = idf.fit(log, window=0.5)
    other = idf.fit(log, window=0.5, method=method, max_iter=500)
    for k in ("A", "B", "C", "f"):
        assert other.params[k].value == pytest.approx(lm.params[k].value, rel=1e-3), k


def test_effort_delay_recovered():
    log = idf.synthetic_log(duration=20.0, model="rolling", sensor=NOISY,
                            seed=21, effort_delay=0.002)
    r = idf.fit(log, delay=True)
    e = r.params["delay"]
    assert e.identified and e.ci95[0] <= log.truth["delay"] <= e.ci95[1], e
    for k in ("A", "B", "C", "f"):
        assert abs(r.params[k].value / log.truth[k] - 1) < NOISY_RTOL, k


def test_nuisance_options_run_and_keep_the_estimates():
    """Effort bias, viscous friction and per-wheel friction on a log that has none: the fit
    finds them near zero / equal and keeps A, B, C, f."""
    log = idf.synthetic_log(duration=20.0, model="paper", sensor=NOISY, seed=22)
    r = idf.fit(log, bias=True, viscous="scalar", per_wheel_f=True)
    for k in ("A", "B", "C", "f"):
        assert abs(r.params[k].value / log.truth[k] - 1) < NOISY_RTOL, k
    for i in range(1, 5):
        assert abs(r.params[f"f{i}"].value / log.truth["f"] - 1) < 3 * NOISY_RTOL
        b = r.params[f"bias{i}"]
        assert b.ci95 is None or b.ci95[0] <= 0.0 <= b.ci95[1] or abs(b.value) < 1e-3
    assert abs(r.params["b"].value) < 1e-4
