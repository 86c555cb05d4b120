"""The design's optimiser (``identification.design._optimize``, ``_problem``): continuation over
harmonics (a richer family's plan is never worse), the levels and the padding it relies on, and
limits as traced values (a design with other limits compiles nothing new).

The fast tests use the small printed-model plan of ``test_design`` (``_design_util.small_plan``),
so its programs are compiled once per process.
"""

import jax
import numpy as np
import pytest
from _design_util import SMALL, small_plan
from jax._src import dispatch, monitoring

import identification as idf
import mecanum_jax as mj
from identification.design import Limits
from identification.design._build import build
from identification.design._optimize import levels, on_rest_planes, pad
from identification.design._problem import jitted_signals
from mecanum_jax.logs import Sensor


class CompileCounter:
    """Counts JAX's traces and XLA compilations while active (``jax.monitoring`` events)."""

    def __init__(self):
        self.traces = 0
        self.compiles = 0

    def _on(self, event, duration, **_):
        if event == dispatch.JAXPR_TRACE_EVENT:
            self.traces += 1
        elif event == dispatch.BACKEND_COMPILE_EVENT:
            self.compiles += 1

    def __enter__(self):
        monitoring.register_event_duration_secs_listener(self._on)
        return self

    def __exit__(self, *exc):
        monitoring.unregister_event_duration_listener(self._on)


def test_levels_of_the_continuation():
    assert levels(3) == [3] and levels(4) == [4]
    assert levels(5) == [4, 5] and levels(12) == [4, 12]
    assert levels(40) == [4, 12, 24, 40] and levels(24) == [4, 12, 24]
    for K in (6, 24, 40, 100):  # a smaller family's levels are a larger one's first levels
        for k in range(2, K):
            lk = levels(k)
            assert levels(K)[: len(lk) - 1] == lk[:-1]


def test_padded_plan_is_the_same_path():
    """The continuation's start: a plan of k harmonics on the rest planes, padded with zeros, is
    the same path in a family of K (the K-harmonic problem contains the k-harmonic optimum)."""
    with jax.enable_x64(True):
        prob = build(mj.ModelParams.paper(), SMALL.checked(), Limits().checked(), "paper", None,
                     Sensor.realistic().checked(), 200.0)
        u = np.random.default_rng(3).standard_normal((3, 2, 4))
        _, sig = jitted_signals(u, prob.d, prob.st)
        v = on_rest_planes(u, prob.d)
        _, sig_v = jitted_signals(pad(v, 12), prob.d, prob.st)
        for a, b in zip(sig, sig_v, strict=True):
            np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(on_rest_planes(v, prob.d), v, rtol=1e-12, atol=1e-14)


def test_other_limits_and_harmonics_compile_nothing():
    """Every limit (torque, margin, wheel speed, speed, yaw rate, acceleration, room, footprint,
    start) and the harmonics (up to the family's width) are traced: a second design with all of
    them changed traces and compiles no program."""
    small_plan()  # the small plan's programs, compiled once per process
    lim = Limits(torque=0.41, torque_margin=0.25, wheel_speed=18.0, speed=0.55, yaw_rate=1.7,
                 acceleration=0.8, room=(3.2, 2.4), footprint=(0.3, 0.28), start=(1.5, 1.1, 0.2))
    with CompileCounter() as n:
        plan = idf.design_excitation(mj.ModelParams.paper(), SMALL.replace(harmonics=7), lim,
                                     model="paper")
    assert (n.traces, n.compiles) == (0, 0)
    assert plan.path.a.shape == (3, 7) and plan.limits == lim
    assert plan.usage["torque"]["allowed"] == pytest.approx(0.75 * 0.41)
    assert max(u["fraction"] for u in plan.usage.values()) > 0.9  # a limit is active


def _criteria(duration, harmonics, steps, starts):
    p = mj.ModelParams.paper()
    mass = float(p.A) * 8.0 / (float(p.R) + float(p.r)) ** 2  # the paper robot's m_pc, (3.9)
    lim = Limits(room=(3.0, 3.0))
    out = []
    for K in harmonics:
        opts = idf.DesignOptions(duration=duration, harmonics=K, steps=steps, starts=starts, baseline=0)
        plan = idf.design_excitation(p, opts, lim, model="rolling", mass=mass)
        out.append(plan)
    return out


def test_criterion_never_worse_with_more_harmonics_fast():
    """Fast twin of the 20 s test: 5 s plans of 4 and 12 harmonics, few steps."""
    plans = _criteria(5.0, (4, 12), steps=4, starts=2)
    crit = [pl.criterion_value for pl in plans]
    assert crit[1] <= crit[0], crit


@pytest.mark.slow
def test_criterion_never_worse_with_more_harmonics():
    """20 s plans of 4, 12, 24 and 40 harmonics (rolling model, mass known, 3 m x 3 m room): the
    criterion (the log-det of the targets' covariance) never increases, i.e. the information's
    log-det never decreases, as harmonics are added; each plan has a limit active, and the plans
    of 24 and 40 harmonics use the torque or the acceleration limit to at least 90%."""
    plans = _criteria(20.0, (4, 12, 24, 40), steps=idf.DesignOptions().steps, starts=idf.DesignOptions().starts)
    crit = [pl.criterion_value for pl in plans]
    assert all(b <= a for a, b in zip(crit, crit[1:], strict=False)), crit
    assert crit[-1] < crit[0] - 0.5, crit  # and the richer family buys something
    for pl in plans:
        worst = max(u["fraction"] for u in pl.usage.values())
        assert 0.97 <= worst <= 1.0 + 1e-9
    for pl in plans[2:]:  # the families of 1 Hz and above use the torque or the acceleration limit
        assert max(pl.usage[n]["fraction"] for n in ("torque", "acceleration")) >= 0.9, pl.usage


def test_disturbance_is_checked_and_counted_by_the_criterion_only():
    """``DesignOptions.disturbance``: a bad value is one line naming it; with it, the optimiser's
    criterion counts a torque the model does not explain as effort noise, while the reported
    prediction stays the sensor's."""
    for bad in (-0.01, float("nan")):
        with pytest.raises(mj.OptionError) as e:
            SMALL.replace(disturbance=bad).checked()
        assert "disturbance" in str(e.value) and "\n" not in str(e.value)
    with jax.enable_x64(True):
        prob = build(mj.ModelParams.paper(), SMALL.replace(disturbance=0.01).checked(),
                     Limits().checked(), "paper", None, Sensor.realistic().checked(), 200.0)
    assert prob.st.noise == Sensor.realistic()
    assert prob.st.criterion_noise.effort_std == pytest.approx(0.01)
    assert prob.st.criterion_noise.effort_rel == Sensor.realistic().effort_rel
