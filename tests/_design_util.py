"""Closed loop for the experiment-design tests and benchmark: a robot whose parameters differ from
the nominal tracks a plan with ``mecanum_jax.montecarlo``'s computed-torque controller (built on
the nominal model), its log (with the plan's sensor noise) goes through ``identification.fit``.

The controller runs at the log rate and its torque is held over each sample (what the log
records, ``hold="zoh"``), integrated by RK4 at ``N_SUB`` substeps per sample; a plant may add what
the model lacks: viscous wheel friction ``b`` (a ``ModelParams`` field) or an effort delay of
whole substeps between the logged torque and the one that acts.
"""

from __future__ import annotations

import functools
import types

import jax
import jax.numpy as jnp
import numpy as np

import identification as idf
import mecanum_jax as mj
from mecanum_jax import montecarlo as mc

N_SUB = 5  # RK4 substeps per log sample (1 ms at 200 Hz), as synthetic_log


SMALL = idf.DesignOptions(duration=4.0, steps=3, starts=2, baseline=3, harmonics=4)


@functools.cache
def small_plan() -> idf.ExcitationPlan:
    """The small printed-model plan (4 s, few optimiser steps) of ``test_design`` and the
    closed-loop fast twin: designed once per process (a plan is read, never changed)."""
    return idf.design_excitation(mj.ModelParams.paper(), SMALL, model="paper")


def perturbed(nominal: mj.ModelParams, seed: int, low: float = 0.1, high: float = 0.3):
    """A robot whose A, B, C, f each differ from the nominal by 10-30% (random sign)."""
    rng = np.random.default_rng(10_000 + seed)
    out = {}
    for k in ("A", "B", "C", "f"):
        r = rng.uniform(low, high) * rng.choice([-1.0, 1.0])
        out[k] = float(getattr(nominal, k)) * (1.0 + r)
    return nominal.replace(**{k: jnp.asarray(v) for k, v in out.items()})


@functools.partial(jax.jit, static_argnames=("model", "n", "delay"))
def _rollout(p_true, ctrl, state0, dt, model, n, delay):
    h = dt / N_SUB

    def sample(carry, k):
        state, queue = carry
        tau_cmd = ctrl(k * dt, state)
        queue = jnp.concatenate([queue[1:], tau_cmd[None]]) if delay else tau_cmd[None]
        acting = queue[0]

        def sub(s, i):
            s2 = mj.step(p_true, s, k * dt + i * h, h, acting, model=model)
            return s2, s2

        state, fine = jax.lax.scan(sub, state, jnp.arange(N_SUB))
        return (state, queue), (fine, tau_cmd)

    queue = jnp.zeros((max(delay, 1), 4), dtype=dt.dtype)
    _, (fine, taus) = jax.lax.scan(sample, (state0, queue), jnp.arange(n))
    return fine, taus


def closed_loop_log(plan, p_true, *, model: str, seed: int, delay_substeps: int = 0,
                    noise=None, kp: float = 5.0, kd: float = 50.0):
    """Track ``plan`` with the true robot ``p_true``; returns ``(log, fine states)``.

    The log holds the controller's torques (the logged effort) and the measured wheel rates
    with ``noise`` (a ``mecanum_jax.logs.Sensor``; default the plan's, the noise its prediction
    assumed), sampled at the plan's rate.
    """
    noise = noise or plan.noise
    rate = plan.log_rate
    dt = jnp.asarray(1.0 / rate)
    nominal = jax.tree.map(jnp.asarray, plan.nominal)
    path = jax.tree.map(jnp.asarray, plan.path)
    ctrl = mc.ComputedTorque(p=nominal, reference=path, kp=kp, kd=kd,
                             tau_max=float(plan.limits.torque), model=model)
    state0 = mc.reference_state(nominal, path, 0.0, jnp.float64)
    n = len(plan.t) - 1
    fine, taus = _rollout(p_true, ctrl, state0, dt, model, n, delay_substeps)
    cat = lambda a, b: jnp.concatenate([jnp.asarray(a)[None], b.reshape((-1,) + b.shape[2:])])  # noqa: E731
    states = jax.tree.map(cat, state0, fine)
    t = np.arange(n * N_SUB + 1) * (1.0 / rate / N_SUB)
    taus = np.concatenate([np.asarray(taus), np.asarray(taus[-1:])])
    traj = types.SimpleNamespace(t=t, phi=np.asarray(states.phi), dphi=np.asarray(states.dphi))
    log = idf.log_from_trajectory(traj, p_true, substeps=N_SUB, tau_samples=taus, sensor=noise,
                                  seed=seed, model=model)
    return log, states


def estimate_of(res, name: str):
    """The fit's estimate of a target name (params or combinations)."""
    return res.params[name] if name in res.params else res.combinations[name]


def truth_of(p_true, name: str) -> float:
    A, B, C, f = (float(getattr(p_true, k)) for k in ("A", "B", "C", "f"))
    N = float(mj.normal_force(p_true))
    return {"A": A, "B": B, "C": C, "f": f, "Nf": N * f, "2A+C": 2 * A + C, "4B+C": 4 * B + C}[name]
