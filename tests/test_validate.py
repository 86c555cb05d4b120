"""``FitResult.validate``: the simulation error of a fit on held-out logs."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import NOISY

import identification as idf
import mecanum_jax as mj
from mecanum_jax import DataError, OptionError

DURATION, RATE = 10.0, 125.0  # s, Hz: two 5 s windows, ten 1 s windows (5.65 h lambda / 0.25: 6
# RK4 substeps for the paper robot and the one below, whatever the starting estimate)
HALF = 0.5  # truth 10-30% off nominal -> identified 5 s RMS at most half the nominal's
SAME = 0.10  # truth = nominal -> identified 5 s RMS within 10% of the nominal's
CHAIN_ATOL = 1e-9  # rad/s: chained segments vs one simulation (float64 rounding, 2000 RK4 steps)


def _log(p, seed):
    return idf.synthetic_log(p, duration=DURATION, rate=RATE, sensor=NOISY,
                             seed=seed)


def _off(p):
    """A robot 10-30% off the paper's (N f / C as the paper's: the same RK4 substeps, so the
    nominal robot's fit below reuses the compiled fit)."""
    return dataclasses.replace(p, A=p.A * 1.25, B=p.B * 0.8, C=p.C * 1.1, f=p.f * 0.88)


@pytest.fixture(scope="module")
def off_fit():
    p = _off(mj.ModelParams.paper())
    train, held = _log(p, 0), _log(p, 1)
    return idf.fit(train), train, held, p


def test_identified_beats_nominal_off_nominal(off_fit):
    r, _, held, _ = off_fit
    v = r.validate(held)
    assert r.validation is v
    assert [h.horizon_s for h in v.horizons] == [1.0, 5.0, None]
    assert [h.windows for h in v.horizons] == [10, 2, 1]
    assert v.rms(5.0, "identified") <= HALF * v.rms(5.0, "baseline"), v.summary()
    for q in ("dphi", "vx", "vy", "wz"):
        h = v.horizon(5.0)
        assert h.errors["identified"][q].rms < h.errors["baseline"][q].rms
        assert h.errors["identified"][q].p95 >= h.errors["identified"][q].rms * 0.9
        assert 0.0 < h.noise_explains("identified", q) <= 1.0
    # the identified model is right: the sensor noise explains most of its error, little of the nominal's
    assert v.horizon(5.0).noise_explains("identified") > 0.5
    assert v.horizon(5.0).noise_explains("baseline") < 0.01
    # a wrong model drifts: the nominal's error grows with the horizon
    assert v.rms(1.0, "baseline") < v.rms(5.0, "baseline")
    assert v.baseline == "nominal"
    assert v.baseline_values["A"] == pytest.approx(float(mj.ModelParams.paper().A))


def test_identified_equals_nominal_on_nominal():
    p = mj.ModelParams.paper()
    r = idf.fit(_log(p, 2))
    v = r.validate(_log(p, 3))
    nom, ide = v.rms(5.0, "baseline"), v.rms(5.0, "identified")
    assert abs(ide - nom) <= SAME * nom, v.summary()


def test_windows_chain_like_one_simulation(off_fit):
    """The 5 s lanes, run as five chained 1 s segments, equal one 5 s simulation from the
    smoothed measured state with the identified parameters (an independent integration)."""
    r, _, held, _ = off_fit
    v = r.validate(held)
    d = v.plot_data
    L = int(round(5.0 * RATE))
    dt = 1.0 / RATE
    x0 = np.asarray(held.dphi[0], float)  # the first sample is the filter's edge: not smoothed
    n_sub = r.context.n_sub
    tau = jnp.asarray(held.tau[:L])
    s0 = mj.State(jnp.zeros(4), jnp.asarray(x0), 0.0, 0.0, 0.0)
    traj = mj.simulate(r.model_params, s0, tau, dt / n_sub, n_steps=(L - 1) * n_sub, model=r.model,
                       smoothing=r.fit["smoothing"], hold="zoh", sample_dt=dt, save_every=n_sub)
    np.testing.assert_allclose(d["identified"][:L], np.asarray(traj.dphi), atol=CHAIN_ATOL)


@pytest.mark.parametrize(("model", "hold"), [("paper", "zoh"), ("rolling", "linear")])
def test_simulate_rates_equals_the_fit_window(model, hold):
    """The validation's integrator (wheel rates alone, effort held per sample) gives the fit's
    window kernel's numbers (``mecanum_jax.simulate``) to rounding: delay, scale and bias too."""
    from identification._model import Spec, simulate_rates, simulate_window

    p = mj.ModelParams.paper()
    names = ("A", "B", "C", "Nf", "kt", "delay", "bias1", "bias2", "bias3", "bias4")
    dt = 1.0 / RATE
    vals = jnp.array([p.A, p.B, p.C, 0.017, 0.9, 0.3 * dt, 2e-3, -1e-3, 5e-4, 0.0])
    geo = jnp.array([p.R, p.r, p.sx, p.sy, p.g])
    rng = np.random.default_rng(0)
    spec = Spec(model, (), names, hold, 3, 40)
    x0 = jnp.asarray(rng.normal(size=spec.nx) * 3.0)
    tau = jnp.asarray(rng.normal(size=(spec.L + 1, 4)) * 0.05)
    z = jnp.zeros(0)
    args = (z, x0, tau, z, vals, geo, dt, 10.0)
    a = jax.jit(simulate_rates, static_argnames="spec")(*args, spec=spec)
    b = jax.jit(simulate_window, static_argnames="spec")(*args, spec=spec)
    assert a.shape == (spec.L, 4)
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-12)


def test_log_of_any_length(off_fit):
    """A held-out log that is not a whole number of windows long: the trailing part is left
    out (it once failed when more than two samples trailed)."""
    r, _, held, _ = off_fit
    n = int(8.7 * RATE)
    cut = dataclasses.replace(held, t=held.t[:n], phi=held.phi[:n], dphi=held.dphi[:n],
                              tau=held.tau[:n], digest="", odom=None)
    v = r.validate(cut)
    assert [h.windows for h in v.horizons] == [8, 1, 1]
    assert v.horizon(1.0).samples == 8 * int(RATE) and np.isfinite(v.rms(None))


def test_baseline_given(off_fit):
    """A baseline of the true values predicts as well as the identified ones; horizons can be
    chosen."""
    r, _, held, p = off_fit
    truth = {"A": float(p.A), "B": float(p.B), "C": float(p.C), "f": float(p.f)}
    v = r.validate(held, baseline=truth, horizons=(0.4, 2.0), baseline_label="truth")
    assert [h.horizon_s for h in v.horizons] == [0.4, 2.0, None]
    assert v.baseline == "truth"
    assert v.rms(2.0, "baseline") == pytest.approx(v.rms(2.0, "identified"), rel=0.05)
    v2 = r.validate(held, baseline=p)  # a ModelParams
    assert v2.rms(None, "baseline") == pytest.approx(v.rms(None, "baseline"), rel=1e-6)


def test_json_and_figure(off_fit, tmp_path):
    r, _, held, _ = off_fit
    r.validate([held, _log(off_fit[3], 4)])
    d = json.loads(r.to_json())
    val = d["validation"]
    assert val["baseline"] == "nominal"
    assert set(val["values"]) == {"baseline", "identified"}
    assert [h["horizon_s"] for h in val["horizons"]] == [1.0, 5.0, None]
    h = val["horizons"][1]
    assert h["windows"] == 4 and h["samples"] == 2 * int(DURATION * RATE)
    for w in ("baseline", "identified"):
        assert set(h[w]) == {"dphi", "vx", "vy", "wz"}
        assert all(h[w][q]["rms"] > 0 and h[w][q]["p95"] > 0 for q in h[w])
        assert all(0 < x <= 1 for x in h["noise_explains"][w].values())
    assert len(val["logs"]) == 2 and val["logs"][0]["rate_noise_std"] > 0
    assert h["identified"]["dphi"]["rms"] == pytest.approx(r.validation.rms(5.0))
    text = r.summary()
    assert "validation on 2 held-out log(s)" in text and "free run" in text
    fig = tmp_path / "fit.png"
    r.plot(fig)
    assert fig.stat().st_size > 20_000
    from mecanum_jax.internal import read_result_file

    (tmp_path / "fit.json").write_text(r.to_json())
    assert read_result_file(tmp_path / "fit.json").values["A"] == pytest.approx(r.params["A"].value)


def test_refusals(off_fit):
    r, train, held, p = off_fit
    with pytest.raises(DataError, match="same data as the training log"):
        r.validate(train)
    copy = dataclasses.replace(train, source="renamed.mcap", warnings=[])
    with pytest.raises(DataError, match="renamed.mcap: holds the same data"):
        r.validate([held, copy])
    with pytest.raises(DataError, match="mass 9.*differs"):
        r.validate(dataclasses.replace(held, mass=9.0))
    with pytest.raises(DataError, match="geometry R=.* m differs from the training log"):
        r.validate(dataclasses.replace(held, geometry={**held.geometry, "R": 1.1 * p.R}))
    with pytest.raises(DataError, match="effort is a current"):
        r.validate(dataclasses.replace(held, effort_kind="current"))
    with pytest.raises(OptionError, match="whole multiple"):
        r.validate(held, horizons=(1.0, 1.5))
    with pytest.raises(OptionError, match="baseline"):
        r.validate(held, baseline={"A": -1.0})
    short = idf.synthetic_log(p, duration=3.0, rate=RATE, seed=7)
    v = r.validate(short)  # shorter than 5 s: that horizon has no windows, and says so
    assert v.horizon(5.0).windows == 0 and "no windows" in v.warnings[0]
    assert np.isnan(v.rms(5.0)) and np.isfinite(v.rms(1.0))


def test_check_held_out_before_a_fit():
    p = mj.ModelParams.paper()
    a, b = _log(p, 5), _log(p, 6)
    idf.check_held_out([b], [a])
    with pytest.raises(DataError, match="same data"):
        idf.check_held_out(a, [b, a])
    digest = dataclasses.replace(b, digest="x" * 64)  # the reader's digest decides where both have one
    with pytest.raises(DataError, match="same data"):
        idf.check_held_out(digest, dataclasses.replace(a, digest="x" * 64))
    with pytest.raises(DataError, match="mass .* differs from the known mass"):
        idf.check_held_out(dataclasses.replace(b, mass=3.0), dataclasses.replace(a, mass=None),
                           mass=2.5)
