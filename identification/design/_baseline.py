"""The baselines a design is judged against: what a user would drive instead of the plan.

Each baseline is a motion of the same duration, start pose and log grid as the plan, predicted
in the same way (``_prediction``, the same noise and model-error terms):

* ``random``: random paths of a rich family, ``max(K, ceil(12 T / 20 s))`` harmonics per
  coordinate (``u ~ N(0, 1)`` in the coordinates of ``_path``), each scaled until its first
  limit is active (the largest factor with every limit kept at every sample, by a grid and a
  bisection); the median over ``n`` of them of each target's relative std and interval;
* ``multisine``: the torque multisine of ``mecanum_jax.multisine`` (0.1-2 Hz, 8 frequencies,
  independent phases per wheel, the MuJoCo plant's default input) scaled so its peak is the
  torque limit, driven in open loop: the nominal robot's motion under it (``mecanum_jax.simulate``)
  is what the prediction and the limits are computed on. Nothing keeps it in the room: its
  excursion (the largest distance of a footprint corner outside the room [m]) is reported;
* ``paper``: the paper's test trajectory (Section 5: a straight line at ``alpha`` with the speed
  profile (4.1), ``mecanum_jax.section5_path``) from the start pose, turned so that its
  body-frame motion is the paper's, with the nominal's inverse dynamics; it identifies little (one
  direction, no rotation), and its room use is reported too.

The plan's ratio is to the best of them (the smallest worst relative std) among those that keep
every limit and the room: `best_baseline`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import mecanum_jax as mj
from mecanum_jax.internal import BETA_SECTION5

from ._limits import corners, usage
from ._optimize import scale_to_limits
from ._path import family_width
from ._prediction import Prediction
from ._problem import jitted_signals
from ._signals import Signals, signals_of_samples

RICH_HARMONICS_PER_20S = 12  # the random baseline's family: at least 12 harmonics per 20 s
MULTISINE = {"f_min": 0.1, "f_max": 2.0, "n_freqs": 8}  # mecanum_jax.multisine's defaults (mujoco_log's input)
KINDS = ("random", "multisine", "paper")
DESCRIPTIONS = {
    "random": "median of {n} random plans of {K} harmonics, each scaled to its first active limit",
    "multisine": "torque multisine (0.1-2 Hz, 8 sines per wheel) at the torque limit's peak, open loop",
    "paper": "the paper's test trajectory (Section 5 line at the speed profile (4.1))",
}


LIMIT_SLACK = 1e-6  # a baseline at a limit keeps it (the random plans are scaled to one)

@dataclasses.dataclass(frozen=True)
class Baseline:
    """One baseline motion and what it predicts of the fit.

    Attributes:
        name: 'random', 'multisine' or 'paper'.
        what: what it is, in words.
        predicted: target -> `Prediction` (for 'random': the median over its plans).
        usage: limit -> largest fraction of the allowed value it uses (the room's: 1 at the wall).
        room_excursion: largest distance [m] of a footprint corner outside the room (0: inside).
        pose: (N, 3) world pose of S [m, m, rad] (room coordinates), for the figure.
    """

    name: str
    what: str
    predicted: dict[str, Prediction]
    usage: dict[str, float]
    room_excursion: float
    pose: np.ndarray

    def worst_rel_std(self) -> float:
        """The largest predicted relative std over the targets."""
        return max(p.rel_std for p in self.predicted.values())

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON types (without the pose)."""
        return {"what": self.what, "predicted": {k: v.as_dict() for k, v in self.predicted.items()},
                "worst_rel_std": self.worst_rel_std(), "limits_fraction": dict(self.usage),
                "room_excursion_m": self.room_excursion, "inside_room": self.room_excursion <= 0.0}


def keeps_limits(b: Baseline) -> bool:
    """Whether a baseline keeps every limit (the room included): a motion the robot may drive."""
    return b.room_excursion <= 0.0 and all(u <= 1.0 + LIMIT_SLACK for u in b.usage.values())


def best_baseline(bases: dict[str, Baseline]) -> str | None:
    """The name of the baseline with the smallest worst relative std among those that keep every
    limit (a motion that leaves the room or breaks a limit cannot be driven instead; it is shown
    beside the plan all the same), or among all where none does; None if none has a finite one."""
    ok = {k: b.worst_rel_std() for k, b in bases.items() if math.isfinite(b.worst_rel_std())}
    kept = {k: v for k, v in ok.items() if keeps_limits(bases[k])}
    pool = kept or ok
    return min(pool, key=pool.get) if pool else None


def room_excursion(pose, room, footprint) -> float:
    """Largest distance [m] of a footprint corner outside the room ``[0, L] x [0, W]`` (0 inside)."""
    xy = np.asarray(corners(jnp.asarray(pose), footprint))
    L, W = room
    out = np.maximum.reduce([-xy[..., 0], xy[..., 0] - L, -xy[..., 1], xy[..., 1] - W])
    return float(max(0.0, np.max(out)))


def _usage(sig: Signals, lim, footprint) -> dict[str, float]:
    return {n: float(np.max(np.asarray(v))) for n, v in usage(sig, lim, footprint).items()}


def _make(name, what, preds, sig, lim, footprint) -> Baseline:
    return Baseline(name, what, preds, _usage(sig, lim, footprint),
                    room_excursion(sig.pose, lim.room, footprint), np.asarray(sig.pose))


def _median(preds: list[dict[str, Prediction]]) -> dict[str, Prediction]:
    out = {}
    for name in preds[0]:
        sd = np.array([p[name].rel_std for p in preds])
        lo = np.array([p[name].interval[0] for p in preds])
        hi = np.array([p[name].interval[1] for p in preds])
        out[name] = Prediction(preds[0][name].value, float(np.median(sd)),
                               [float(np.median(lo)), float(np.median(hi))])
    return out


def random_rich(prob, opts, model: str, predict, n: int, seed: int) -> Baseline:  # noqa: ARG001
    """``n`` random plans of the rich family, each at its first active limit (module docstring).

    The plans are coordinates of the design's own family (the plan's compiled programs, every
    limit a traced value), so a second design compiles nothing for them either."""
    lim, footprint = prob.limits, prob.footprint
    T = float(opts.duration)
    K = max(opts.n_harmonics(), math.ceil(RICH_HARMONICS_PER_20S * T / 20.0))
    K = min(K, family_width(opts.n_harmonics()))  # the design's programs' width
    rng = np.random.default_rng(seed)
    us = rng.standard_normal((max(n, 1), 3, 2, K))
    cs = scale_to_limits(us, prob.d, prob.st)
    preds, sigs = [], []
    for u, c in zip(us, cs, strict=True):
        if not c > 0:
            continue  # not even the smallest factor keeps the limits: not a plan
        _, sig = jitted_signals(c * u, prob.d, prob.st)
        preds.append(predict(sig))
        sigs.append(sig)
    if not preds:
        raise ValueError("no random plan keeps the limits")
    med = _median(preds)
    worsts = [max(pr[k].rel_std for k in pr) for pr in preds]
    rep = int(np.argsort(worsts)[len(worsts) // 2])  # the median plan, for the figure and the usage
    return _make("random", DESCRIPTIONS["random"].format(n=len(preds), K=K), med, sigs[rep], lim, footprint)


def multisine_signals(prob, model: str, seed: int, peak: float) -> Signals:
    """The nominal robot under the open-loop torque multisine of peak ``peak`` [N m], from the
    start pose, on the plan's grid (held between samples, as the MuJoCo plant holds it)."""
    p, t = prob.p, prob.d.t
    N = int(t.shape[0])
    rate = prob.st.setting.rate
    ms = mj.multisine(jax.random.key(seed), amplitude=1.0, dtype=jnp.float64, **MULTISINE)
    tau = jax.vmap(ms)(t)
    tau = tau * (peak / jnp.max(jnp.abs(tau)))
    x0, y0, yaw0 = (float(v) for v in prob.limits.start_pose())
    state0 = mj.State(jnp.zeros(4), jnp.zeros(4), jnp.asarray(x0), jnp.asarray(y0), jnp.asarray(yaw0))
    n_sub = int(prob.st.setting.spec.n_sub)
    traj = mj.simulate(p, state0, tau, 1.0 / rate / n_sub, (N - 1) * n_sub, model=model,
                       smoothing=float(prob.d.sharp), hold="zoh", sample_dt=1.0 / rate, save_every=n_sub)
    pose = jnp.stack([traj.x_S, traj.y_S, traj.beta], axis=1)
    vel = jnp.asarray(traj.v_world)
    acc = jnp.gradient(vel, 1.0 / rate, axis=0)
    v_body = jnp.asarray(traj.v_body)
    a_body = jnp.gradient(v_body, 1.0 / rate, axis=0)
    dphi = jnp.asarray(traj.dphi)
    ddphi = jnp.gradient(dphi, 1.0 / rate, axis=0)
    return Signals(t, pose, vel, acc, v_body, a_body, dphi, ddphi, tau)


def paper_signals(prob, model: str) -> Signals:
    """The paper's Section 5 trajectory from the start pose (its body-frame motion kept), with
    the nominal's inverse dynamics, on the plan's grid."""
    p, t = prob.p, prob.d.t
    pt = jax.vmap(mj.section5_path)(t)
    x0, y0, yaw0 = (float(v) for v in prob.limits.start_pose())
    rot = yaw0 - float(BETA_SECTION5)
    c, s = math.cos(rot), math.sin(rot)

    def turn(q, origin):
        return jnp.stack([origin[0] + c * q[:, 0] - s * q[:, 1], origin[1] + s * q[:, 0] + c * q[:, 1],
                          origin[2] + q[:, 2] * 0.0], axis=1)

    pose = turn(pt.pose, (x0, y0, yaw0))
    vel = turn(pt.vel, (0.0, 0.0, 0.0))
    acc = turn(pt.acc, (0.0, 0.0, 0.0))
    return jax.jit(signals_of_samples, static_argnames=("model",))(t, pose, vel, acc, p, model=model,
                                                                    smoothing=prob.d.sharp)


def baselines(prob, opts, model: str, predict, seed: int) -> dict[str, Baseline]:
    """Every baseline of the module docstring, by name.

    Args:
        prob: the design problem (``_build.Problem``).
        opts: the design options (duration, harmonics, ``baseline``: the random plans' number).
        model: the model designed for.
        predict: signals -> {target: Prediction}.
        seed: seeds the random plans (the multisine's phases: ``opts.seed``, as
            ``identification.export.mujoco_log(seed=)`` seeds its multisine).
    """
    lim, footprint = prob.limits, prob.footprint
    out = {"random": random_rich(prob, opts, model, predict, int(opts.baseline), seed)}
    sig = multisine_signals(prob, model, opts.seed, float(lim.torque))
    out["multisine"] = _make("multisine", DESCRIPTIONS["multisine"], predict(sig), sig, lim, footprint)
    sig = paper_signals(prob, model)
    out["paper"] = _make("paper", DESCRIPTIONS["paper"], predict(sig), sig, lim, footprint)
    return out

