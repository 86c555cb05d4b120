"""Calibrations that several calibration test files check, each run once per process.

The files ``test_calibrate*.py`` are one xdist group (``conftest.GROUPS``): they run in one
worker, so a calibration cached here is made once for all of them (and once under ``-p
no:xdist``). The results are shared: a test may read them, never change them.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import io
import json
import pathlib
import shutil
import tempfile

# the real robot's read flags (its README's calibration table was made with them)
REAL_READ = ["--position-unit", "ticks", "--counts-per-rev", "42", "--gear-ratio", "5",
             "--velocity-unit", "rad/min", "--nominal", "k=0.07,s=0.369"]


@functools.cache
def flat_calibration():
    """A 30 s synthetic log that never turns (seed 9: its windows have the 60 s logs' capture
    buckets) and its calibration: s and the lever arm are not identified."""
    from identification import calibrate, calibration_log

    log = calibration_log(9, rotation=False, duration=30)
    return log, calibrate(log)


@functools.cache
def real_cli_calibration(bag2: str, bag1: str):
    """``mecanum-jax calibrate bag2 REAL_READ --validate bag1 --json --plot`` run once:
    (rc, stdout, stderr, JSON dict, JSON path, plot path). Validation does not change the fit,
    so the JSON's parameters are those of ``calibrate bag2 REAL_READ`` alone."""
    from mecanum_jax.cli import main

    folder = pathlib.Path(tempfile.mkdtemp(prefix="mecanum-jax-test-real-calib-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    out, fig = folder / "calib.json", folder / "calib.png"
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        rc = main(["calibrate", bag2, "--validate", bag1, *REAL_READ, "--json", str(out),
                   "--plot", str(fig)])
    d = json.loads(out.read_text()) if out.exists() else None
    return rc, so.getvalue(), se.getvalue(), d, out, fig


def check_bag1_alone(r1, s2_value: float, k2_ci95) -> None:
    """A log that hardly turns (result ``r1``) against one that turns (its s and k's interval):
    s not identified, or its interval holds the other's s; the two k intervals overlap (k is
    seen by both logs)."""
    s1 = r1.params["s"]
    assert (not s1.identified) or (s1.ci95[0] <= s2_value <= s1.ci95[1])
    k1 = r1.params["k"]
    assert k1.ci95[0] <= k2_ci95[1] and k2_ci95[0] <= k1.ci95[1]
