"""Computed-torque tracking controller (3.28) with PD on wheel rates, and its references."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mecanum_jax as mj
from mecanum_jax import montecarlo as mc

DT, N = 1e-3, 4_000  # 4 s at 1 kHz of a brisk profile (4.1): start at 1 s, stop at 3 s
FAST = dict(t_r=1.0, t_h=3.0)


def _track(plant_p, ctrl, plant_model="paper", n=N, save_every=10):  # noqa: D103
    s0 = mc.reference_state(ctrl.p, ctrl.reference)
    tr = mj.simulate(plant_p, s0, ctrl, DT, n, model=plant_model, save_every=save_every)
    ref = jax.vmap(ctrl.reference)(tr.t)
    return float(np.max(np.hypot(tr.x_S - ref[:, 0], tr.y_S - ref[:, 1]))), tr


def test_references_kinematics_are_derivatives_of_pose():
    t = jnp.linspace(0.0, 10.0, 2001)
    for ref in (mc.Line(), mc.Circle(radius=0.7, turn=1.0), mc.FigureEight(size=1.3, turn=0.5)):
        pose, vel, acc = jax.jit(jax.vmap(ref.kinematics))(t)
        np.testing.assert_allclose(np.gradient(pose, t, axis=0)[1:-1], vel[1:-1], atol=2e-4)
        np.testing.assert_allclose(np.gradient(vel, t, axis=0)[1:-1], acc[1:-1], atol=2e-3)
    # the line is the Section 5 path of the core
    pt = mj.section5_path(t)
    np.testing.assert_allclose(jax.jit(jax.vmap(mc.Line()))(t), pt.pose.T, atol=1e-15)
    circle = jax.jit(jax.vmap(mc.Circle(radius=0.7)))(t)
    np.testing.assert_allclose(np.hypot(circle[:, 0], circle[:, 1] - 0.7), 0.7, rtol=1e-12)


def test_tracks_section5_line_when_models_match_and_worse_when_not():
    p = mj.ModelParams.paper()
    wrong = p.replace(A=1.3 * p.A, C=0.8 * p.C, f=1.5 * p.f)
    line = mc.Line(**FAST)
    matched, tr = _track(p, mc.ComputedTorque(p, line))
    assert matched < 1e-9  # exact model, from the set state: only integration error
    closed, _ = _track(wrong, mc.ComputedTorque(p, line))
    opened, _ = _track(wrong, mc.ComputedTorque(p, line, feedback=False))
    assert 1e-5 < closed < 5e-3  # the feedback holds a 30% mass error to millimetres
    assert opened > 100 * closed  # open loop it drifts off by decimetres or more
    better, _ = _track(wrong, mc.ComputedTorque(p, line, kp=20.0, kd=100.0))
    assert better < closed  # stiffer gains, smaller error


def test_model_mismatch_matters_only_when_platform_turns():
    p = mj.ModelParams.paper()
    turning = mc.Circle(radius=0.5, turn=1.0, **FAST)
    same, _ = _track(p, mc.ComputedTorque(p, turning, model="rolling"), plant_model="rolling")
    other, _ = _track(p, mc.ComputedTorque(p, turning, model="paper"), plant_model="rolling")
    assert same < 1e-9 and other > 1e-4  # (on the Section 5 line, beta constant, they agree)


def test_torque_limit_is_respected():
    p = mj.ModelParams.paper()
    ctrl = mc.ComputedTorque(p.replace(A=2 * p.A), mc.Line(**FAST), tau_max=0.04)
    _, tr = _track(p, ctrl)
    assert np.max(np.abs(tr.tau)) <= 0.04 + 1e-15
    assert np.isclose(np.max(np.abs(tr.tau)), 0.04)


def test_controller_keeps_float32():
    p = mj.ModelParams.paper().astype(jnp.float32)
    ref = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), mc.Line())
    ctrl = mc.ComputedTorque(p, ref)
    s0 = mc.reference_state(p, ref, 0.0, jnp.float32)
    tau = jax.jit(lambda c, t, s: c(t, s))(ctrl, jnp.float32(3.0), s0)
    assert tau.dtype == jnp.float32 and s0.x_S.dtype == jnp.float32


@pytest.mark.parametrize("d", [0.1, -3.0, 7.0, -math.pi + 1e-9])
def test_wrap_angle(d):
    w = float(mc.wrap_angle(jnp.asarray(d)))
    assert -math.pi <= w <= math.pi and math.isclose(math.sin(w), math.sin(d), abs_tol=1e-12)
