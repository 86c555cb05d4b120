"""Residual analysis after a fit: does what is left over keep structure the model lacks?

The fit's residuals are simulation errors over multiple-shooting windows, each window started
from its own state. With the model right they are still strongly correlated in time: the
effort's own noise is integrated by the dynamics, so the residual is close to a random walk
(lag-1 autocorrelation ~0.9) and a plain whiteness test would always fail. The tests here are
on the residual's increments within each window (``e[t+1] - e[t]``, no pair across a window
boundary), which undo that integration: with the model right they are the effort noise's
one-step response (white) plus the differenced rate noise (lag-1 autocorrelation -1/2), and a
missing torque ``dtau`` adds ``dt M^-1 dtau`` to them, sample by sample. Following Ljung
(System Identification, 2nd ed., ch. 16.6), each test compares a correlation with what the
noise model predicts for it, with a band from Bartlett's formula for the log's length:

* ``autocorrelation``: the increments' autocorrelation at lags 1..K against the one the noise
  model predicts (the fit's simulated effort-noise response plus white rate noise; the band
  widened by that simulation's own sampling error); a missing term driven by the motion
  (viscous friction, a wrong mass, exact Coulomb friction) makes them smoother.
* ``effort``: their cross-correlation with the logged effort at lags -K..K (effort leading at
  positive lags); a missing torque proportional to the effort (a wrong scale).
* ``effort rate``: with the effort's rate (a Savitzky-Golay derivative over +-50 ms, which
  keeps the effort noise's own share, correlated with the residual under a right model too,
  out of the band); an actuation delay ``d`` misses ``-d dtau/dt``.
* ``wheel rate``: with the simulated wheel rates; viscous friction ``b dphi`` missing.
* ``friction sign``: with ``sgn(dphi) - tanh(k dphi / 2)`` of the simulated rates, the
  difference between an exact sgn and the fitted sigmoid (4.2), large only near zero
  crossings; exact Coulomb friction fitted with the sigmoid, or a sharpness off. Its band is
  the larger of Bartlett's and White's (the residual's variance near the crossings counts).
* ``drift``: the mean increment of each wheel (a slope in every window), by a cluster t-test
  over the windows (5 or more); a constant effort bias per wheel.

Residuals at the solver's precision (a noise-free log fitted with the right model) are not
tested. Each test's statistic is its largest ``|value - null| / sd`` over wheels and lags; its
threshold is the normal quantile that holds the family-wise false-alarm rate of that test to
``ALPHA`` (Bonferroni over the wheels and lags). ``K`` covers ``LAG_S`` = 50 ms.
"""

from __future__ import annotations

import dataclasses
import math
from statistics import NormalDist
from typing import Any

import numpy as np

from ._uncertainty import t_quantile

LAG_S = 0.05  # lags covered by the cross-correlations [s]
RATE_HALF_S = 0.05  # half-width of the effort-rate derivative filter [s]
ALPHA = 0.002  # family-wise false-alarm rate of each test (six tests: about 1% in all)
MIN_WINDOWS_DRIFT = 5  # the drift test's cluster t needs this many windows
PRECISION_REL = 1e-5  # residuals under this fraction of the RMS wheel rate: the solver's own

_CAUSES = {
    "autocorrelation": "residuals smoother than the noise explains: a missing term driven by the "
                       "motion (viscous friction? try --viscous; the friction's shape near "
                       "standstill, a wrong mass or model)",
    "effort": "residuals follow the effort itself: a torque proportional to it is missing (an "
              "effort scale off? a weak wheel?)",
    "effort rate": "residuals correlate with the effort's rate: the effort acts earlier or later "
                   "than logged (an actuation delay? try --delay)",
    "wheel rate": "residuals correlate with the wheel rates: a torque proportional to the speed is "
                  "missing (viscous friction? try --viscous)",
    "friction sign": "residuals correlate with the sign of the wheel rates near zero: the "
                     "friction's shape near standstill differs from the fitted sigmoid (exact "
                     "Coulomb friction? try a sharper --smoothing)",
    "drift": "residuals drift in every window: a constant torque per wheel is missing (an "
             "effort bias? try --bias)",
}


@dataclasses.dataclass(frozen=True)
class ResidualTest:
    """One residual test (see the module docstring of ``identification._residuals``).

    Attributes:
        name: 'autocorrelation', 'effort', 'effort rate', 'wheel rate', 'friction sign' or
            'drift'.
        lags_s: (K,) lags [s] (positive: the regressor leads the residual); [0] for drift.
        values: (K, 4) per lag and wheel, the correlation [1] (drift: the mean increment over
            its standard deviation [1]).
        null: (K, 4) what the noise model predicts for ``values`` [1].
        band: (K, 4) half-width of the 95% band of ``values`` about ``null`` for one lag and
            wheel [1].
        statistic: largest ``|values - null|`` in standard deviations [1].
        threshold: the statistic's limit (family-wise ``ALPHA`` over wheels and lags) [1].
        passed: ``statistic <= threshold``.
        wheel: the wheel (1-4) of the largest deviation.
        lag_s: its lag [s].
    """

    name: str
    lags_s: list[float]
    values: list[list[float]]
    null: list[list[float]]
    band: list[list[float]]
    statistic: float
    threshold: float
    passed: bool
    wheel: int
    lag_s: float

    def to_dict(self) -> dict[str, Any]:
        """The test as plain Python objects (the JSON's layout)."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class ResidualTests:
    """The residual tests of one fit (``FitResult.fit["residual_tests"]``).

    Readable as a mapping too (``fit["residual_tests"]["passed"]``).

    Attributes:
        tests: the tests by name ([`ResidualTest`][identification.ResidualTest]).
        passed: whether every test passed.
        samples: residual increments tested, per wheel.
        windows: shooting windows.
        skipped: tests not run and why (by name).
    """

    tests: dict[str, ResidualTest]
    passed: bool
    samples: int
    windows: int
    skipped: dict[str, str]

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def failed(self) -> list[ResidualTest]:
        """The tests that failed, worst first."""
        bad = [t for t in self.tests.values() if not t.passed]
        return sorted(bad, key=lambda t: -t.statistic / t.threshold)

    def findings(self) -> list[str]:
        """What each failed test suggests, one sentence each, worst first."""
        return [f"{_CAUSES[t.name]} ({t.name} test {t.statistic:.3g} > {t.threshold:.3g}, wheel "
                f"{t.wheel}{_lag_text(t)})" for t in self.failed()]

    def summary(self) -> str:
        """One line: each test's statistic against its threshold."""
        parts = [f"{n} {t.statistic:.2g}/{t.threshold:.2g}{'' if t.passed else ' FAIL'}"
                 for n, t in self.tests.items()]
        head = "passed" if self.passed else "FAILED"
        if not self.tests:
            return f"residual tests not run: {'; '.join(self.skipped.values())}"
        return (f"residual tests {head} (statistic / threshold, in standard deviations): "
                + ", ".join(parts))

    def to_dict(self) -> dict[str, Any]:
        """The tests as plain Python objects (the JSON's layout)."""
        return {"passed": self.passed, "samples": self.samples, "windows": self.windows,
                "alpha": ALPHA, "skipped": dict(self.skipped),
                "tests": {n: t.to_dict() for n, t in self.tests.items()}}


def _lag_text(t: ResidualTest) -> str:
    if t.name == "drift":
        return ""
    ms = 1e3 * t.lag_s
    return f", peak at lag {ms:+.3g} ms"


def _xcorr(a: np.ndarray, b: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """corr(a[t], b[t - k]) per lag k and wheel, pairs within windows only; (W, n, 4) inputs."""
    W, n, _ = a.shape
    a = a - a.mean(axis=(0, 1))
    b = b - b.mean(axis=(0, 1))
    sa = np.sqrt(np.mean(a**2, axis=(0, 1)))
    sb = np.sqrt(np.mean(b**2, axis=(0, 1)))
    scale = W * n * np.where(sa * sb > 0, sa * sb, np.inf)
    out = np.empty((len(lags), a.shape[2]))
    for i, k in enumerate(lags):
        k = int(k)
        if k >= 0:
            out[i] = np.sum(a[:, k:] * b[:, : n - k], axis=(0, 1))
        else:
            out[i] = np.sum(a[:, : n + k] * b[:, -k:], axis=(0, 1))
    return out / scale


def _white(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """White's heteroscedasticity-consistent variance of the lag-0 correlation of ``a`` and
    ``b`` per wheel: Bartlett's formula is too narrow where the residual's variance changes with
    a sparse regressor (large near the wheels' zero crossings)."""
    a = a - a.mean(axis=(0, 1))
    b = b - b.mean(axis=(0, 1))
    sa = np.sqrt(np.mean(a**2, axis=(0, 1)))
    sb = np.sqrt(np.mean(b**2, axis=(0, 1)))
    p = a * b / np.where(sa * sb > 0, sa * sb, np.inf)
    return np.mean(p**2, axis=(0, 1)) / (p.shape[0] * p.shape[1])


def _sg_rate(x: np.ndarray, m: int) -> np.ndarray:
    """Savitzky-Golay first derivative (per sample) over +-m samples along axis 1, ends held."""
    n = x.shape[1]
    pad = np.concatenate([np.repeat(x[:, :1], m, 1), x, np.repeat(x[:, -1:], m, 1)], 1)
    j = np.arange(-m, m + 1)
    c = j / np.sum(j**2)
    return sum(c[i] * pad[:, i: i + n] for i in range(2 * m + 1))


def _limit(count: int) -> float:
    """Two-sided normal quantile holding ``count`` comparisons to a family-wise ``ALPHA``."""
    return NormalDist().inv_cdf(1.0 - ALPHA / (2 * max(count, 1)))


def _test(name, lags, dt, values, null, sd, threshold) -> ResidualTest:
    dev = np.abs(values - null) / np.where(sd > 0, sd, np.inf)
    i, w = np.unravel_index(int(np.argmax(dev)), dev.shape)
    stat = float(dev[i, w])
    return ResidualTest(name=name, lags_s=[float(k * dt) for k in lags], values=values.tolist(),
                        null=null.tolist(), band=(1.96 * sd).tolist(), statistic=stat,
                        threshold=float(threshold), passed=bool(stat <= threshold), wheel=int(w) + 1,
                        lag_s=float(lags[i] * dt))


def residual_tests(res, y, tau, dt: float, noise_std: float, noise_res, sharpness: float) -> ResidualTests:
    """The residual tests of one group's fit (NumPy, after the fit).

    Args:
        res: (W, L, 4) simulated minus measured wheel rates of each window [rad/s].
        y: (W, L, 4) measured wheel rates [rad/s].
        tau: (W, L + 1, 4) effort of each window, the first sample the one before it [N m, or
            the log's effort unit].
        dt: sample period [s].
        noise_std: white wheel-rate noise [rad/s].
        noise_res: (W, L, 4) the fitted model's response to white effort noise of the
            estimated level [rad/s], or None where the effort has no noise.
        sharpness: the friction sigmoid's sharpness k fitted [s/rad].

    Returns:
        The [`ResidualTests`][identification.ResidualTests].
    """
    res, y, tau = (np.asarray(a, float) for a in (res, y, tau))
    if np.sqrt(np.mean(res**2)) <= PRECISION_REL * np.sqrt(np.mean(y**2)):  # a noise-free log
        return ResidualTests(tests={}, passed=True, samples=0, windows=int(res.shape[0]), skipped={
            "all": f"the residuals are at the solver's precision (under {PRECISION_REL:g} of the RMS "
                   "wheel rate): nothing to test"})
    z = np.diff(res, axis=1)  # increments within windows: (W, n, 4)
    W, n, nw = z.shape
    N = W * n
    K = max(1, min(int(round(LAG_S / dt)), n // 4))
    m = max(2, min(int(round(RATE_HALF_S / dt)), n // 4))
    J = 2 * K  # lags summed in Bartlett's formula
    u = tau[:, 1:n + 1]  # the effort held over each increment (zero-order hold)
    du = _sg_rate(tau[:, 1:], m)[:, :n]
    ys = (y + res)[:, :n]  # simulated rates: no sensor noise
    s = np.sign(ys) - np.tanh(0.5 * sharpness * ys)
    rzz = _xcorr(z, z, np.arange(J + 1))
    tests = {}
    # autocorrelation against the noise model's: effort-noise response + white rate noise
    pos = np.arange(1, K + 1)
    cov = np.zeros((J + 1, nw))
    share = np.zeros(nw)  # of the predicted variance, the part from one simulated realisation
    if noise_res is not None:
        zd = np.diff(np.asarray(noise_res, float), axis=1)
        cov += _xcorr(zd, zd, np.arange(J + 1)) * np.mean(zd**2, axis=(0, 1))
        share = cov[0].copy()
    cov[0] += 2 * noise_std**2
    cov[1] -= noise_std**2
    share = share / np.where(cov[0] > 0, cov[0], np.inf)
    rho0 = cov / np.where(cov[0] > 0, cov[0], np.inf)
    # Bartlett's large-lag variance, widened by the sampling error of the simulated part of the
    # prediction (a realisation as long as the log: its share squared)
    var = (1 + 2 * np.sum(rho0[1:] ** 2, axis=0)) / N * (1.0 + share**2)
    tests["autocorrelation"] = _test("autocorrelation", pos, dt, rzz[pos], rho0[pos],
                                     np.broadcast_to(np.sqrt(var), (K, nw)), _limit(K * nw))
    lags = np.arange(-K, K + 1)
    for name, x in (("effort", u), ("effort rate", du), ("wheel rate", ys), ("friction sign", s)):
        rxx = _xcorr(x, x, np.arange(J + 1))
        var = np.maximum(1 + 2 * np.sum(rzz[1:] * rxx[1:], axis=0), 0.05) / N  # Bartlett
        if name == "friction sign":  # a sparse regressor: the residual's variance where it is
            var = np.maximum(var, _white(z, x))  # non-zero counts (White's variance)
        tests[name] = _test(name, lags, dt, _xcorr(z, x, lags), np.zeros((len(lags), nw)),
                            np.broadcast_to(np.sqrt(var), (len(lags), nw)), _limit(len(lags) * nw))
    skipped = {}
    if W >= MIN_WINDOWS_DRIFT:  # cluster t over the windows' mean increments
        wm = z.mean(axis=1)  # (W, 4)
        sd = wm.std(axis=0, ddof=1) / math.sqrt(W)
        scale = z.std(axis=(0, 1))
        scale = np.where(scale > 0, scale, 1.0)
        lim = t_quantile(1.0 - ALPHA / (2 * nw), W - 1)
        tests["drift"] = _test("drift", np.zeros(1), dt, (wm.mean(axis=0) / scale)[None],
                               np.zeros((1, nw)), (sd / scale)[None], lim)
    else:
        skipped["drift"] = f"needs {MIN_WINDOWS_DRIFT} windows or more (the log has {W})"
    return ResidualTests(tests=tests, passed=all(t.passed for t in tests.values()), samples=int(N),
                         windows=int(W), skipped=skipped)


def amend_verdict(lines: list[str], tests: ResidualTests | None) -> list[str]:
    """The verdict with the residual tests' word: 'model fits' only where they pass.

    Args:
        lines: the verdict lines of ``_verdict.verdict``.
        tests: the residual tests, or None (the verdict unchanged).

    Returns:
        The lines, the 'model fits' one replaced by what the failed tests suggest, and where
        a misfit is already said, those suggestions added after it.
    """
    if tests is None or tests.passed:
        return list(lines)
    found = tests.findings()
    head = ("RESIDUAL STRUCTURE: the residuals keep structure the model does not explain, so the "
            "estimates and their intervals carry model error: ")
    out = []
    for ln in lines:
        if ln.startswith("model fits:"):
            ln = head + "; ".join(found) + " (" + ln[len("model fits: "):] + ")"
        out.append(ln)
    if not any(ln.startswith("RESIDUAL STRUCTURE") for ln in out):
        out.append("RESIDUAL STRUCTURE: " + "; ".join(found))
    return out
