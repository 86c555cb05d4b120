"""Coverage of the calibration's 95% intervals over 20 synthetic logs (slow: ~20 calibrations).

The issue's acceptance: each parameter's interval covers the truth in at least 17 of 20 seeds,
and every estimate is within the accuracy of ``tests/test_calibrate.py``.
"""

import pytest

from identification import calibrate, calibration_log

SEEDS = range(20)
MIN_COVERED = 17
NAMES = ("k", "s", "lateral", "heading_offset", "lever_x", "lever_y", "time_offset", "velocity_lag")


@pytest.mark.slow
def test_intervals_cover_the_truth_over_20_seeds():
    from test_calibrate import check_accuracy

    covered = dict.fromkeys(NAMES, 0)
    for seed in SEEDS:
        log = calibration_log(seed)
        r = calibrate(log)
        check_accuracy(r, log.truth)
        for n in NAMES:
            e = r.params[n]
            covered[n] += bool(e.ci95 and e.ci95[0] <= log.truth[n] <= e.ci95[1])
    assert all(c >= MIN_COVERED for c in covered.values()), covered
