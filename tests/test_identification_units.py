"""Unit tests of the identification pieces: filter, noise estimate, regression, LM algebra,
gradients of the window residual, validation messages, model choice."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.test_util import check_grads

import identification as idf
import mecanum_jax as mj
from identification import _data, _lm, _model
from identification._fit import choose_model
from mecanum_jax.logs import Sensor

SG_DERIV_RTOL = 1e-4  # cubic Savitzky-Golay on a 1 Hz sine sampled at 200 Hz, 0.1 s window
NOISE_EST_RTOL = 0.1  # noise std from 4000 samples: sampling error ~1-2%, signal leakage small
REGRESSION_RTOL = 0.01  # closed form on a noise-free log: filter bias only
SCHUR_RTOL = 1e-9  # Schur-complement step vs a dense solve of the same system (rounding)


def test_savgol_zero_phase_derivative():
    dt = 0.005
    t = np.arange(400) * dt
    x = np.stack([np.sin(2 * np.pi * t + k) for k in range(4)], axis=1)
    xs, dxs, m = idf.savgol(x, dt)
    tt = t[m:-m]
    expect = np.stack([2 * np.pi * np.cos(2 * np.pi * tt + k) for k in range(4)], axis=1)
    # no lag: a causal filter would be off by ~ window/2 x the second derivative
    assert np.max(np.abs(dxs - expect)) < SG_DERIV_RTOL * 2 * np.pi
    assert np.max(np.abs(xs - x[m:-m])) < SG_DERIV_RTOL


@pytest.mark.parametrize("sigma", [0.01, 0.1])
def test_noise_std_estimate(sigma):
    rng = np.random.default_rng(0)
    dt = 0.005
    t = np.arange(4000) * dt
    x = 5 * np.sin(2 * np.pi * 0.5 * t)[:, None] + rng.normal(0, sigma, (4000, 4))
    assert idf.noise_std(x, dt) == pytest.approx(sigma, rel=NOISE_EST_RTOL)


@pytest.mark.parametrize("model", ["paper", "rolling"])
def test_regression_noise_free(model):
    log = idf.synthetic_log(duration=6.0, model=model, seed=3)
    d = _data.validate_log(log)
    prior = {"A": 1e-3, "B": 1e-4, "C": 1e-3, "Nf": 0.01}  # deliberately off
    r = idf.regression([d], model, 10.0, ("A", "B", "C", "Nf"), {"kt": 1.0}, prior, {})
    for i, k in enumerate(r.names):
        assert r.value[i] == pytest.approx(log.truth[k], rel=REGRESSION_RTOL), k
        assert np.isfinite(r.rel_std[i]) and r.rel_std[i] < 0.05


def test_regression_flags_undetermined_rotation():
    log = idf.synthetic_log(duration=6.0, model="rolling", modes=(1, 2), seed=3)
    d = _data.validate_log(log)
    prior = {"A": 1e-3, "B": 1e-4, "C": 1e-3, "Nf": 0.01}
    r = idf.regression([d], "rolling", 10.0, ("A", "B", "C", "Nf"), {"kt": 1.0}, prior, {})
    assert np.isinf(r.rel_std[r.names.index("B")])
    assert r.rel_std[r.names.index("Nf")] < 0.01


def test_schur_solve_matches_dense():
    rng = np.random.default_rng(1)
    W, n, P, nx = 5, 30, 4, 3
    J = rng.normal(size=(W, n, P + nx))
    r = rng.normal(size=(W, n))
    z = rng.normal(size=P)
    pr = _lm.Problem(y=None, tau=None, weight=None, pad=np.zeros(W), refs=None, fixed=None,
                     geo=None, z_prior=np.zeros(P), prior_prec=np.eye(P) * 0.01, dt=None,
                     sharp=None)
    # jitted: two compiled programs instead of one per operation run eagerly
    ne = jax.jit(_lm.normal_equations, static_argnums=4)(jnp.asarray(z), jnp.asarray(r), jnp.asarray(J), pr, P)
    lam = 0.1
    dz, dX = jax.jit(_lm.schur_solve)(ne, lam)
    # dense system over (z, x0_1..x0_W)
    N = P + W * nx
    Jd = np.zeros((W * n, N))
    for w in range(W):
        Jd[w * n:(w + 1) * n, :P] = J[w, :, :P]
        Jd[w * n:(w + 1) * n, P + w * nx:P + (w + 1) * nx] = J[w, :, P:]
    H = Jd.T @ Jd
    H[:P, :P] += 0.01 * np.eye(P)
    g = Jd.T @ r.ravel()
    g[:P] += 0.01 * z
    H = H + lam * np.diag(np.diag(H))
    d = -np.linalg.solve(H, g)
    assert np.allclose(dz, d[:P], rtol=SCHUR_RTOL, atol=1e-12)
    assert np.allclose(np.asarray(dX).ravel(), d[P:], rtol=SCHUR_RTOL, atol=1e-12)


@pytest.mark.parametrize("model", [pytest.param("paper", marks=pytest.mark.slow), "rolling"])
def test_window_residual_grads_in_log_coordinates(model):
    """Forward and reverse derivatives of the shooting residual against central differences,
    in the fit's own O(1) coordinates (log of A, B, C, N f around the paper's values)."""
    p = mj.ModelParams.paper()
    refs = jnp.array([p.A, p.B, p.C, float(mj.normal_force(p) * p.f)])
    geo = jnp.array([p.R, p.r, p.sx, p.sy, p.g])
    L = 8
    spec = _model.Spec(model, ("A", "B", "C", "Nf"), ("kt",), "zoh", 2, L)
    rng = np.random.default_rng(2)
    # the fit's windows: L samples of wheel rates, L + 1 of effort (the first the sample before)
    tau = jnp.asarray(0.05 * rng.normal(size=(L + 1, 4)))
    y = jnp.asarray(rng.normal(size=(L, 4)))
    x0 = jnp.asarray(2.0 + rng.uniform(size=spec.nx))  # away from sgn(0)

    @jax.jit
    def f(z, x0):
        return _model.window_residual(z, x0, y, tau, jnp.ones(L), refs, jnp.array([1.0]), geo,
                                      0.005, 10.0, spec)

    z = jnp.asarray(0.1 * rng.normal(size=4))
    check_grads(f, (z, x0), order=1, modes=("fwd", "rev"),
                eps=float(jnp.finfo(jnp.float64).resolution) ** (1 / 3))


def _log(**changes):
    log = idf.synthetic_log(duration=2.0, seed=1)
    return dataclasses.replace(log, **changes)


@pytest.mark.parametrize("changes, match", [
    (dict(tau=None), "effort missing: this log cannot identify dynamics"),
    (dict(effort_kind="absent"), "effort missing"),
    (dict(geometry=None), "geometry unknown"),
])
def test_validate_log_messages(changes, match):
    with pytest.raises(ValueError, match=match):
        _data.validate_log(_log(**changes))


def test_validate_log_nan_short_nonuniform():
    log = _log()
    tau = log.tau.copy()
    tau[50, 2] = np.nan
    with pytest.raises(ValueError, match="effort has NaN.*sample 50"):
        _data.validate_log(dataclasses.replace(log, tau=tau))
    with pytest.raises(ValueError, match="needs at least 1 s"):
        _data.validate_log(dataclasses.replace(log, t=log.t[:100], phi=log.phi[:100],
                                               dphi=log.dphi[:100], tau=log.tau[:100]))
    t = log.t.copy()
    t[10] += 0.001
    with pytest.raises(ValueError, match="uniform"):
        _data.validate_log(dataclasses.replace(log, t=t))
    with pytest.raises(ValueError, match="never move"):
        _data.validate_log(dataclasses.replace(log, dphi=np.zeros_like(log.dphi)))


def test_unknown_hold_is_linear_with_warning():
    d = _data.validate_log(_log(hold=None))
    assert d.hold == "linear" and any("linear interpolation" in w for w in d.warnings)


def test_choose_model():
    log = _log()
    assert choose_model([log], None)[0] == "paper"  # the log's truth says so
    foreign = dataclasses.replace(log, truth=None, metadata={})
    m, why = choose_model([foreign], None)
    assert m == "rolling" and "physically right" in why
    assert choose_model([foreign], "paper") == ("paper", "chosen with --model")
    with pytest.raises(ValueError, match="model = 'bogus': must be one of"):
        choose_model([log], "bogus")


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="newton"), "method = 'newton': must be one of"),
    (dict(fix={"D": 1.0}), "fix = 'D': unknown parameter"),
    (dict(fix={"f": 0.002}), "needs A known"),
    (dict(fix={"C": -1.0}), r"fix\['C'\] = -1.0: must be finite and > 0"),
    (dict(mass="heavy"), "mass = 'heavy': must be a number"),
    (dict(mass="metadata"), "records no mass"),
    (dict(window=0.0), "window = 0.0: must be finite and > 0"),
    (dict(initial="guess"), "initial = 'guess': must be one of"),
])
def test_fit_option_errors(kwargs, match):
    log = _log(mass=None) if kwargs.get("mass") == "metadata" else _log()
    with pytest.raises(ValueError, match=match):
        idf.fit(log, **kwargs)


def test_synthetic_noise_model():
    clean = idf.synthetic_log(duration=2.0, seed=4)
    noise = Sensor(ticks_per_rev=1024, velocity_std=0.05, effort_rel=0.02)
    noisy = idf.synthetic_log(duration=2.0, seed=4, sensor=noise)
    q = 2 * np.pi / 1024
    assert np.allclose(noisy.phi / q, np.round(noisy.phi / q))
    assert np.std(noisy.dphi - clean.dphi) == pytest.approx(0.05, rel=0.1)
    rms = np.sqrt(np.mean(clean.tau**2))
    assert np.std(noisy.tau - clean.tau) == pytest.approx(0.02 * rms, rel=0.1)
    # a rolling log's wheel rates lie in range(J): dphi1 + dphi2 = dphi3 + dphi4
    roll = idf.synthetic_log(duration=2.0, seed=4, model="rolling")
    assert np.max(np.abs(roll.dphi[:, 0] + roll.dphi[:, 1] - roll.dphi[:, 2] - roll.dphi[:, 3])) < 1e-9


def test_import_is_light():
    """``import identification`` imports neither mcap (only the CLI reads logs) nor optax (only
    the optax methods need it)."""
    import subprocess
    import sys

    code = "import sys, identification; print('mcap' in sys.modules, 'optax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
