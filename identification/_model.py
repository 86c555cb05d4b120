"""What is fitted, and the residual of one shooting window (a pure, unbatched kernel).

Global parameters are held as a vector ``z`` of O(1) coordinates: ``value = ref * exp(z)`` for
positive quantities (A, B, C, N f, the torque constant, the per-wheel effort gains: log
coordinates, so they stay positive)
and ``value = ref * z`` for signed ones (effort biases, viscous friction). ``ref`` is the
starting value (or a scale), so every coordinate starts near 0 or 1 whatever the robot's size.

The friction parameters fitted are torques (``N f`` [N m], the torque the friction applies), as
in the regressor ``theta = (A, B, C, N f)``; the field ``f = N f / N`` with
``N = m_pc g / 4 = 2 A g / k^2`` (3.47) is derived from it (``_params.FRICTION``, ``normal_force``).

An optional effort delay ``delay`` [s] (between 0 and one sample period; signed coordinate)
shifts the held effort: over a sample interval the delayed signal averages to
``(1 - a) tau_j + a tau_(j-1)`` with ``a = delay / dt``, which is what the interval's
integral of the delayed zero-order hold gives.

Window residual: simulate the chosen model from the window's start rates ``x0`` (estimated with
the parameters; the rolling model's are 3 modal rates, its state lies in range(J)) with the
logged effort held as the log says, ``n_sub`` RK4 substeps per sample, and return
``(simulated - measured) / sigma`` for the wheel rates of all L samples.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax.numpy as jnp
from jax import lax

import mecanum_jax as mj
from mecanum_jax.internal import explicit_step

from ._params import FRICTION, normal_force, positive


@dataclasses.dataclass(frozen=True)
class Spec:
    """Static structure of a fit (hashable: part of the jit cache key).

    Attributes:
        model: 'paper' or 'rolling'.
        names: free global parameters, in the order of ``z``.
        fixed: names of parameters held at given values.
        hold: 'zoh' or 'linear'.
        n_sub: RK4 substeps per log sample.
        L: samples per window.
    """

    model: str
    names: tuple[str, ...]
    fixed: tuple[str, ...]
    hold: str
    n_sub: int
    L: int

    @property
    def nx(self) -> int:
        """Window start-state size: 4 wheel rates, or 3 modal rates for the rolling model."""
        return mj.model_of(self.model).n_dof

    @property
    def is_log(self) -> tuple[bool, ...]:
        return tuple(positive(n) for n in self.names)

    def has(self, name: str) -> bool:
        return name in self.names or name in self.fixed


def values_of(z, refs, fixed_vals, spec: Spec) -> dict[str, Any]:
    """Physical values of all parameters (free from z, fixed as given)."""
    out = {}
    for i, (name, lg) in enumerate(zip(spec.names, spec.is_log, strict=True)):
        out[name] = refs[i] * jnp.exp(z[i]) if lg else refs[i] * z[i]
    for j, name in enumerate(spec.fixed):
        out[name] = fixed_vals[j]
    return out


def model_of(v: dict[str, Any], geo) -> tuple[mj.ModelParams, Any, Any]:
    """``(ModelParams, effort scale (scalar, or (4,) with per-wheel gains), effort bias (4,))``
    from parameter values.

    Args:
        v: values by name (``values_of``).
        geo: (R, r, sx, sy, g).
    """
    R, r, sx, sy, g = geo[0], geo[1], geo[2], geo[3], geo[4]
    N = normal_force(v["A"], R, r, g)
    friction = {}
    for t in FRICTION:  # each term's field from its torque, one or per wheel
        torque = v[t.key] if t.key in v else jnp.stack([v[k] for k in t.wheel_keys])
        friction[t.field] = t.of_torque(torque, N)
    if "b" in v:
        b = v["b"]
    elif "b1" in v:
        b = jnp.stack([v[f"b{i}"] for i in range(1, 5)])
    else:
        b = None
    kt = v.get("kt", 1.0)
    if "gain1" in v:  # relative gains per wheel, their product 1 (the common scale is kt's)
        g1, g2, g3 = v["gain1"], v["gain2"], v["gain3"]
        kt = kt * jnp.stack([g1, g2, g3, 1.0 / (g1 * g2 * g3)])
    if "bias1" in v:
        bias = jnp.stack([v[f"bias{i}"] for i in range(1, 5)])
    else:
        bias = jnp.zeros(4, dtype=jnp.result_type(v["A"]))
    p = mj.ModelParams(A=v["A"], B=v["B"], C=v["C"], **friction, R=R, r=r, sx=sx, sy=sy, g=g, b=b)
    return p, kt, bias


def effort_torque(tau, v: dict[str, Any], kt, bias, dt):
    """The torque (L, 4) acting over each of a window's samples, from its logged effort (L + 1, 4)
    (the sample before the window first): delayed, scaled by ``kt`` and offset by ``bias``.

    The effort acts ``delay`` after it was logged (``v["delay"]`` in [0, dt], when fitted): over
    each sample interval the delayed held effort averages to ``(1 - a) tau_j + a tau_(j-1)``,
    ``a = delay / dt``.
    """
    if "delay" in v:
        a = v["delay"] / dt
        tau = (1.0 - a) * tau[1:] + a * tau[:-1]
    else:
        tau = tau[1:]
    return kt * tau + bias  # effort samples in torque units


def simulate_window(z, x0, tau, refs, fixed_vals, geo, dt, sharp, spec: Spec, save_every=None):
    """Simulated wheel rates (L, 4) of one window, by the public ``mecanum_jax.simulate``.

    The reference the fit's kernel ``simulate_rates`` is checked against (``tests/test_validate.py``).
    ``save_every=1`` saves every substep and keeps each sample's (the same numbers; a program
    quicker to trace and compile, for code that runs once, as the validation does)."""
    v = values_of(z, refs, fixed_vals, spec)
    p, kt, bias = model_of(v, geo)
    u = effort_torque(tau, v, kt, bias, dt)
    if spec.hold == "zoh":
        u = u[: spec.L - 1]
    dphi0 = mj.model_of(spec.model).rates_of_state(x0)
    state0 = mj.State(jnp.zeros_like(dphi0), dphi0, 0.0 * dphi0[0], 0.0 * dphi0[0], 0.0 * dphi0[0])
    every = spec.n_sub if save_every is None else save_every
    traj = mj.simulate(
        p, state0, u, dt / spec.n_sub, n_steps=(spec.L - 1) * spec.n_sub, model=spec.model,
        smoothing=sharp, hold=spec.hold, sample_dt=dt, save_every=every,
    )
    return traj.dphi[:: spec.n_sub // every]


def simulate_rates(z, x0, tau, refs, fixed_vals, geo, dt, sharp, spec: Spec):
    """Simulated wheel rates (L, 4) of one window: the numbers of ``simulate_window``, cheaper.

    The same RK4 steps (``spec.n_sub`` per sample) of the same dynamics, (3.29) or the rolling
    model (``mecanum_jax.forward_dynamics``), from the same start and effort (delay, scale and
    bias of ``effort_torque``), integrating the wheel rates alone: they do not
    depend on the wheel angles or the pose, which ``mecanum_jax.simulate`` also integrates. A
    scan over samples holds each sample's effort (``zoh``) or interpolates it linearly over the
    sample (``linear``), with a loop over its substeps inside: a smaller program per step,
    quicker to trace and compile, that the fit's windows (``window_residual``) and the long runs
    of ``_validate`` (thousands of sequential steps) use; equal to ``simulate_window`` to
    rounding (``tests/test_validate.py``).
    """
    v = values_of(z, refs, fixed_vals, spec)
    p, kt, bias = model_of(v, geo)
    u = effort_torque(tau, v, kt, bias, dt)
    m = mj.model_of(spec.model)
    d0 = m.project_rates(p, m.rates_of_state(x0))  # where mecanum_jax.simulate starts
    h = dt / spec.n_sub

    def sample(d, u01):
        u0, u1 = u01

        def substep(i, y):
            def rates(y, n, c):
                if spec.hold == "zoh":
                    uc = u0
                else:  # the linear hold's weight at the stage time (i + c) h within the sample
                    w = (i + c) / spec.n_sub
                    uc = (1.0 - w) * u0 + w * u1
                return mj.forward_dynamics(p, y, uc, spec.model, sharp), None

            return explicit_step(rates, y, i, h, "rk4")[0]

        return lax.fori_loop(0, spec.n_sub, substep, d), d

    d_end, ds = lax.scan(sample, d0, (u[:-1], u[1:]))
    return jnp.concatenate([ds, d_end[None]], axis=0)


def window_residual(z, x0, y, tau, weight, refs, fixed_vals, geo, dt, sharp, spec: Spec):
    """Weighted wheel-rate residuals of one window, flattened to (4 L,).

    The window is simulated by ``simulate_rates``: the numbers of ``simulate_window`` (the
    public ``mecanum_jax.simulate``) to rounding, in a program that traces and compiles in
    about two thirds of the time (it integrates the wheel rates alone)."""
    sim = simulate_rates(z, x0, tau, refs, fixed_vals, geo, dt, sharp, spec)
    return ((sim - y) * weight[:, None]).reshape(-1)
