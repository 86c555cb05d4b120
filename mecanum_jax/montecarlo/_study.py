"""Monte Carlo studies: sample robots, run them in memory-bounded chunks, summarise.

* Samplers draw per-robot parameters: :class:`Normal`, :class:`Uniform`, :class:`LogNormal`
  (``LogNormal.spread(nominal, 0.1)``: mean ``nominal``, relative standard deviation 10%, always
  positive) per field of :class:`ModelParams` (:class:`ParamSampler`), or jointly from an
  identification fit and its covariance (:class:`FitSampler`, read from the ``identify`` JSON).
* Robot i's draws use ``fold_in(key, i)``: they do not depend on the chunk size or the number
  of devices.
* :func:`run_study` runs the robots in chunks of ``chunk_size`` through :func:`rollout` (the
  structure-of-arrays batched integrator, sharded over all devices), writes each chunk to
  ``DIR/chunks/chunk_NNNNN.npz`` when it finishes (an interrupted study resumes where it
  stopped) and finally ``DIR/robots.npz`` (per-robot parameters, outcomes, status),
  ``DIR/paths.npz`` (decimated paths of the first ``n_paths`` robots) and ``DIR/summary.json``
  (quantiles with bootstrap standard errors). No full time history is ever held.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax import ModelParams, normal_force

from ._controller import ComputedTorque, Line, reference_state
from ._rollout import DIVERGED, LIMIT, OK, PEAK_TORQUE, Summary, heading_error, position_error, rollout

INVALID = 3  # a draw with a non-positive parameter (possible with a fit's normal covariance)
STATUS_NAMES = {OK: "ok", DIVERGED: "diverged", LIMIT: "torque_limit", INVALID: "invalid_params"}
FIELDS = ("A", "B", "C", "f", "R", "r", "sx", "sy", "g")
QUANTILES = (0.05, 0.5, 0.95, 0.99)


# --------------------------------------------------------------------------- distributions
@dataclasses.dataclass(frozen=True)
class Normal:
    """Normal distribution ``N(mean, std^2)``."""

    mean: float
    std: float

    def sample(self, key, dtype):
        return self.mean + self.std * jax.random.normal(key, (), dtype)


@dataclasses.dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[low, high)``."""

    low: float
    high: float

    def sample(self, key, dtype):
        return jax.random.uniform(key, (), dtype, self.low, self.high)


@dataclasses.dataclass(frozen=True)
class LogNormal:
    """``exp(N(mu, sigma^2))``; :meth:`spread` parametrises it by mean and relative std."""

    mu: float
    sigma: float

    @classmethod
    def spread(cls, mean: float, rel_std: float) -> LogNormal:
        """Mean ``mean`` and standard deviation ``rel_std * mean`` (``rel_std`` = 0.1 for 10%)."""
        if mean <= 0 or rel_std < 0:
            raise ValueError(f"log-normal spread needs mean > 0 and rel_std >= 0, got {mean}, {rel_std}")
        s2 = math.log1p(rel_std**2)
        return cls(math.log(mean) - 0.5 * s2, math.sqrt(s2))

    def sample(self, key, dtype):
        return jnp.exp(self.mu + self.sigma * jax.random.normal(key, (), dtype))


# --------------------------------------------------------------------------- samplers
@dataclasses.dataclass(frozen=True)
class ParamSampler:
    """Independent per-field draws around a nominal :class:`ModelParams`.

    Attributes:
        nominal: the nominal parameters (fields not in ``dists`` stay at their value).
        dists: ``{field: distribution}`` with fields of ModelParams (A, B, C, f, R, r, sx, sy, g).
    """

    nominal: ModelParams
    dists: tuple  # ((name, dist), ...), hashable

    def __init__(self, nominal: ModelParams, dists: dict | Sequence):
        items = tuple(sorted(dict(dists).items()))
        for name, _ in items:
            if name not in FIELDS:
                raise ValueError(f"cannot sample parameter {name!r}; choose from {', '.join(FIELDS)}")
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "dists", items)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.dists)

    def draw(self, key, dtype) -> dict:
        """One robot's sampled fields ``{name: scalar}`` (pure; vmapped over robots)."""
        keys = jax.random.split(key, max(len(self.dists), 1))
        return {n: d.sample(k, dtype) for (n, d), k in zip(self.dists, keys, strict=False)}

    def describe(self) -> dict:
        return {n: dataclasses.asdict(d) | {"kind": type(d).__name__} for n, d in self.dists}


def parse_spread(text: str, nominal: ModelParams) -> ParamSampler:
    """Parse ``"A=5%,B=10%,f=0.3"`` into log-normal spreads (relative standard deviations).

    Raises:
        ValueError: a malformed item, an unknown parameter or a negative spread.
    """
    dists = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, eq, val = item.partition("=")
        name, val = name.strip(), val.strip()
        if not eq or not name or not val:
            raise ValueError(f"bad --spread item {item!r}: expected NAME=PERCENT%, e.g. A=5%")
        if name not in FIELDS:
            raise ValueError(f"bad --spread item {item!r}: unknown parameter {name!r} "
                             f"(choose from {', '.join(FIELDS)})")
        try:
            rel = float(val[:-1]) / 100.0 if val.endswith("%") else float(val)
        except ValueError:
            raise ValueError(f"bad --spread item {item!r}: {val!r} is not a number") from None
        if not val.endswith("%") and rel > 1:
            raise ValueError(f"bad --spread item {item!r}: write a percentage ({val}%) or a "
                             f"fraction <= 1 ({rel / 100:g})")
        if not (rel >= 0 and math.isfinite(rel)):
            raise ValueError(f"bad --spread item {item!r}: the spread must be >= 0")
        mean = float(np.mean(np.asarray(getattr(nominal, name))))
        dists[name] = LogNormal.spread(mean, rel)
    return ParamSampler(nominal, dists)


def _canon(name: str) -> str:
    n = name.replace(" ", "").replace("_", "").replace("*", "")
    return "Nf" if n.lower() == "nf" else n


@dataclasses.dataclass(frozen=True)
class FitSampler:
    """Joint normal draws from an identification fit ``mean`` and ``covariance``.

    ``names`` are fields of ModelParams or ``"Nf"`` (the friction torque N f; f then follows
    from the drawn A through N = m_pc g / 4, (3.47)). Parameters of the fit that were not
    identified stay at their fitted value; the fit's nuisance quantities (torque constant,
    effort biases, ...) are dropped, leaving the marginal distribution of the rest; the fit's
    ``geometry`` (R, r, sx, sy), when present, replaces the nominal one. Draws with a non-positive value are flagged
    ``INVALID`` by :func:`run_study`.
    """

    nominal: ModelParams
    names: tuple
    mean: tuple
    chol: tuple  # lower Cholesky factor, rows as tuples (hashable)

    @classmethod
    def from_json(cls, path: str, nominal: ModelParams | None = None) -> FitSampler:
        """Read the ``identify`` JSON: ``{"params": {name: {"value", "std", "identified"}},
        "covariance": {"names": [...], "matrix": [[...]]}}``.

        Raises:
            ValueError: the file is not such a fit (the message names what is missing).
        """
        try:
            with open(path) as fh:
                fit = json.load(fh)
        except json.JSONDecodeError as e:
            raise ValueError(f"--from-fit {path}: not JSON ({e})") from None
        if not isinstance(fit, dict) or not isinstance(fit.get("params"), dict):
            raise ValueError(f"--from-fit {path}: no 'params' object")
        params = {_canon(k): v for k, v in fit["params"].items()}
        nominal = nominal or ModelParams.paper()
        fixed = {}
        for name, entry in params.items():
            value = entry.get("value") if isinstance(entry, dict) else entry
            if name in FIELDS and value is not None:
                fixed[name] = float(value)
        nominal = nominal.replace(**fixed)
        cov = fit.get("covariance") or {}
        names = [_canon(n) for n in cov.get("names", [])]
        matrix = np.asarray(cov.get("matrix", np.zeros((0, 0))), dtype=float)
        if matrix.shape != (len(names), len(names)):
            raise ValueError(f"--from-fit {path}: covariance matrix of shape {matrix.shape} "
                             f"does not match its {len(names)} names")
        geometry = fit.get("geometry")
        if isinstance(geometry, dict):
            nominal = nominal.replace(**{k: float(v) for k, v in geometry.items()
                                         if k in ("R", "r", "sx", "sy", "g") and v is not None})
        # Nuisance quantities of the fit (torque constant, biases, per-wheel arms) are not
        # parameters of the model: drop them, which leaves the marginal normal of the rest.
        keep = [i for i, n in enumerate(names)
                if (n in FIELDS or n == "Nf")
                and params.get(n, {}).get("identified", True) is not False]
        names = [names[i] for i in keep]
        matrix = matrix[np.ix_(keep, keep)]
        for n in names:
            if n not in params or params[n].get("value") is None:
                raise ValueError(f"--from-fit {path}: parameter {n!r} has no 'value'")
        if not names:
            raise ValueError(f"--from-fit {path}: no identified parameters with a covariance")
        mean = [float(params[n]["value"]) for n in names]
        w, v = np.linalg.eigh(0.5 * (matrix + matrix.T))  # robust square root of a PSD matrix
        if np.any(w < -1e-9 * max(np.max(np.abs(w)), 1e-300)):
            raise ValueError(f"--from-fit {path}: the covariance matrix is not positive semi-definite")
        root = v * np.sqrt(np.clip(w, 0.0, None))
        return cls(nominal, tuple(names), tuple(mean), tuple(map(tuple, root)))

    def draw(self, key, dtype) -> dict:
        z = jax.random.normal(key, (len(self.names),), dtype)
        x = jnp.asarray(self.mean, dtype) + jnp.asarray(self.chol, dtype) @ z
        out = {n: x[i] for i, n in enumerate(self.names) if n != "Nf"}
        if "Nf" in self.names:
            p = self.nominal.replace(**{k: v for k, v in out.items()})
            out["f"] = x[self.names.index("Nf")] / normal_force(p)  # (3.47)
        return out

    @property
    def sampled_fields(self) -> tuple[str, ...]:
        return tuple(sorted({("f" if n == "Nf" else n) for n in self.names}))

    def describe(self) -> dict:
        return {"kind": "fit", "names": list(self.names), "mean": list(self.mean),
                "chol": [list(r) for r in self.chol]}


def _fields_of(sampler) -> tuple[str, ...]:
    return sampler.sampled_fields if hasattr(sampler, "sampled_fields") else sampler.names


def sample_params(sampler, key, robots, dtype=jnp.float32) -> dict:
    """Draws of robots ``robots`` (indices): ``{field: (len(robots),) array}``.

    Robot i always gets ``sampler.draw(fold_in(key, i))``, whatever else is drawn with it.
    """
    idx = jnp.asarray(robots, jnp.uint32)
    return _draw_jit(sampler, key, idx, jnp.dtype(dtype))


def _draw(sampler, key, idx, dtype):
    k = jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i), 2)[0])(idx)
    return jax.vmap(lambda ki: sampler.draw(ki, dtype))(k)


_draw_jit = jax.jit(_draw, static_argnums=(0, 3))


def robot_keys(key, robots):
    """The per-robot keys handed to user ``controller`` / ``initial_state`` functions."""
    idx = jnp.asarray(robots, jnp.uint32)
    return jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i), 2)[1])(idx)


# --------------------------------------------------------------------------- statistics
def quantiles(x, qs: Sequence[float] = QUANTILES, n_boot: int = 200, seed: int = 0) -> dict:
    """Quantiles of the finite values of x, each with a bootstrap standard error.

    Returns:
        ``{"n": count, "mean": m, "q05": [value, stderr], ...}`` (NaN when x has no finite value).
    """
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    out: dict[str, Any] = {"n": int(x.size), "mean": float(np.mean(x)) if x.size else math.nan}
    if x.size == 0:
        return out | {f"q{round(100 * q):02d}": [math.nan, math.nan] for q in qs}
    rng = np.random.default_rng(seed)
    boots = np.empty((n_boot, len(qs)))
    for i in range(n_boot):
        boots[i] = np.quantile(x[rng.integers(0, x.size, x.size)], qs)
    for j, q in enumerate(qs):
        out[f"q{round(100 * q):02d}"] = [float(np.quantile(x, q)), float(np.std(boots[:, j], ddof=1))]
    return out


# --------------------------------------------------------------------------- progress
class _Progress:
    def __init__(self, total: int, enabled: bool, stream=None):
        self.total, self.enabled, self.stream = total, enabled, stream or sys.stderr
        self.t0 = time.perf_counter()

    def update(self, done: int, robots: int):
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        frac = done / max(self.total, 1)
        eta = el / frac - el if frac > 0 else math.nan
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r[{bar:<30}] {done}/{self.total} chunks, {robots} robots, "
                          f"{el:6.1f} s, eta {eta:6.1f} s")
        self.stream.flush()
        if done == self.total:
            self.stream.write("\n")


# --------------------------------------------------------------------------- the study
@dataclasses.dataclass
class StudyResult:
    """What :func:`run_study` returns (and writes to ``out``).

    Attributes:
        robots: ``{name: (N,) array}``: ``robot``, the sampled parameter fields, every outcome,
            ``peak_wheel_rate``, ``status``, final ``x_S``, ``y_S``, ``beta``.
        summary: ``{outcome: quantiles(...)}`` over robots with status OK, plus ``status_counts``.
        t_paths, paths: saved times and the ``(n_saved, n_paths, 3)`` poses of the first robots.
        out: the output directory (or None).
    """

    robots: dict
    summary: dict
    t_paths: np.ndarray
    paths: np.ndarray
    out: str | None


def default_outcomes(reference) -> tuple[Summary, ...]:
    """Path deviation (max over time), final position and heading errors, peak torque."""
    return (
        position_error(reference, "path_deviation", "max"),
        position_error(reference, "final_position_error", "final"),
        heading_error(reference, "final_heading_error", "final"),
        heading_error(reference, "heading_deviation", "max"),
        PEAK_TORQUE,
    )


def _name(fn) -> str | None:
    """How a user function is named in the study's identity (its code is not hashed)."""
    if fn is None:
        return None
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', type(fn).__name__)}"


def _config_hash(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_study(
    n_robots: int, sampler, *, duration: float = 10.0, dt: float = 1e-3, seed: int = 0,
    reference=None, controller: Callable | None = None, initial_state: Callable | None = None,
    outcomes: Sequence[Summary] | None = None, plant_model: str = "paper",
    controller_model: str = "paper", feedback: bool = True, tau_max: float = math.inf,
    kp: float = 5.0, kd: float = 50.0, smoothing="paper", integrator: str = "rk4",
    dtype=jnp.float32, chunk_size: int = 10_000, n_paths: int = 20, path_every: int | None = None,
    out: str | None = None, resume: bool = True, progress: bool | None = None,
    max_wheel_rate: float = 1e4, on_chunk: Callable | None = None, n_boot: int = 200,
    label: str = "",
) -> StudyResult:
    """Run a Monte Carlo study of ``n_robots`` robots in chunks.

    Args:
        n_robots: number of robots N.
        sampler: :class:`ParamSampler`, :class:`FitSampler` or any object with ``nominal``,
            ``names`` and a pure ``draw(key, dtype) -> {field: scalar}``.
        duration, dt: simulated time and RK4 step [s].
        seed: robot i's draws come from ``fold_in(PRNGKey(seed), i)``.
        reference: the path to track (default the Section 5 :class:`Line`).
        controller: ``controller(key, p_robot) -> tau`` giving robot i's torque, a pytree
            callable ``tau(t, state)`` (vmapped: its array leaves become per robot). Default:
            :class:`ComputedTorque` on the nominal parameters (the controller's model is off
            from the robot's by the draw).
        initial_state: ``initial_state(key, p_robot) -> State``; default the reference's set
            state at t = 0 for the nominal model.
        outcomes: per-robot :class:`Summary` list (default :func:`default_outcomes`).
        plant_model, controller_model: 'paper' or 'rolling'.
        feedback: ``False``: open-loop feed-forward torques from the nominal model.
        tau_max: motor torque limit [N m]; a robot that reaches it gets status ``LIMIT``.
        kp, kd: controller gains [1/s].
        smoothing, integrator: as in :func:`simulate`.
        dtype: float32 (fast; enough for spreads) or float64 (needs ``jax_enable_x64``).
        chunk_size: robots per chunk (bounds memory).
        n_paths: keep decimated paths of robots 0 .. n_paths-1; path_every: decimation.
        out: output directory; chunks are written as they finish. None keeps all in memory.
        resume: reuse finished chunks of the same study found in ``out``.
        progress: print a progress bar (default: when stderr is a terminal).
        max_wheel_rate: a robot faster than this [rad/s] is ``DIVERGED``.
        on_chunk: ``on_chunk(chunk_index, n_chunks)`` called after each chunk is saved.
        n_boot: bootstrap resamples for the quantile error bars.
        label: free text stored with the study (part of its identity for resuming).

    Returns:
        A :class:`StudyResult`.

    Raises:
        ValueError: bad options, or ``out`` holds a different study.
    """
    dtype = jnp.dtype(dtype)
    if dtype not in (jnp.float32, jnp.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise ValueError("float64 needs jax.config.update('jax_enable_x64', True) at startup")
    n_robots, chunk_size = int(n_robots), int(chunk_size)
    if n_robots < 1 or chunk_size < 1:
        raise ValueError(f"n_robots and chunk_size must be >= 1, got {n_robots}, {chunk_size}")
    if not (dt > 0 and duration > 0):
        raise ValueError(f"duration and dt must be positive, got {duration}, {dt}")
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise ValueError(f"duration {duration} is shorter than one step of {dt}")
    path_every = max(1, n_steps // 200) if path_every is None else int(path_every)
    while n_steps % path_every:
        path_every -= 1
    chunk_size = min(chunk_size, n_robots)
    n_chunks = -(-n_robots // chunk_size)
    reference = Line() if reference is None else reference
    reference = jax.tree.map(lambda x: jnp.asarray(x, dtype), reference)
    nominal = sampler.nominal.astype(dtype)
    shared_tau = None
    if controller is None:  # shared by all robots: the reference is computed once per stage
        shared_tau = ComputedTorque(nominal, reference, *(jnp.asarray(x, dtype) for x in (kp, kd, tau_max)),
                                    controller_model, feedback)
    if initial_state is None:
        s_nom = reference_state(nominal, reference, 0.0, dtype)

        def initial_state(key, p_robot):
            return s_nom

    outcomes = default_outcomes(reference) if outcomes is None else tuple(outcomes)
    fields = _fields_of(sampler)
    config = {
        "n_robots": n_robots, "chunk_size": chunk_size, "seed": seed, "duration": duration,
        "dt": dt, "plant_model": plant_model, "controller_model": controller_model,
        "feedback": feedback, "tau_max": tau_max, "kp": kp, "kd": kd, "dtype": dtype.name,
        "smoothing": smoothing, "integrator": integrator, "sampler": sampler.describe(),
        "reference": repr(reference), "outcomes": [s.name for s in outcomes],
        "n_paths": n_paths, "path_every": path_every, "label": label,
        "controller": _name(controller), "initial_state": _name(initial_state),
    }
    chunk_dir = None
    if out is not None:
        chunk_dir = _prepare_out(out, config, resume)
    key = jax.random.key(seed)
    prog = _Progress(n_chunks, sys.stderr.isatty() if progress is None else progress)
    n_keep = min(n_paths, chunk_size)
    pieces, paths, t_paths = [], None, None
    for c in range(n_chunks):
        path = os.path.join(chunk_dir, f"chunk_{c:05d}.npz") if chunk_dir else None
        if path and os.path.exists(path):
            with np.load(path) as z:
                piece = {k: z[k] for k in z.files}
        else:
            lo = c * chunk_size
            idx = np.minimum(np.arange(lo, lo + chunk_size), n_robots - 1)  # pad the last chunk
            piece = _run_chunk(
                idx, sampler, nominal, fields, key, dtype, controller or shared_tau, initial_state,
                outcomes,
                n_steps, dt, plant_model, smoothing, integrator, n_keep, path_every,
                max_wheel_rate, tau_max,
            )
            n_real = min(chunk_size, n_robots - lo)
            piece = {k: (v[:n_real] if k not in ("paths", "t_paths") else v) for k, v in piece.items()}
            if lo >= n_paths:
                piece.pop("paths"), piece.pop("t_paths")
            if path:
                _save_npz(path, piece)
        if "paths" in piece:
            p_new = piece.pop("paths")[:, : max(0, n_paths - c * chunk_size)]
            t_paths = piece.pop("t_paths")
            paths = p_new if paths is None else np.concatenate([paths, p_new], axis=1)
        pieces.append(piece)
        prog.update(c + 1, min((c + 1) * chunk_size, n_robots))
        if on_chunk is not None:
            on_chunk(c, n_chunks)
    robots = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
    summary = summarise(robots, [s.name for s in outcomes] + ["peak_wheel_rate"], n_boot)
    paths = np.zeros((0, 0, 3)) if paths is None else paths
    t_paths = np.zeros((0,)) if t_paths is None else t_paths
    if out is not None:
        _save_npz(os.path.join(out, "robots.npz"), robots)
        _save_npz(os.path.join(out, "paths.npz"), {"t": t_paths, "paths": paths})
        with open(os.path.join(out, "summary.json"), "w") if jax.process_index() == 0 \
                else open(os.devnull, "w") as fh:
            json.dump({"config": config, "summary": summary}, fh, indent=1, default=str)
    return StudyResult(robots, summary, t_paths, paths, out)


def summarise(robots: dict, names: Sequence[str], n_boot: int = 200) -> dict:
    """Quantiles with bootstrap errors of each outcome over the robots with status OK."""
    ok = robots["status"] == OK
    out = {n: quantiles(robots[n][ok], n_boot=n_boot) for n in names}
    out["status_counts"] = {STATUS_NAMES.get(int(s), str(int(s))): int(np.sum(robots["status"] == s))
                            for s in np.unique(robots["status"])}
    return out


def _prepare_out(out: str, config: dict, resume: bool) -> str:
    chunk_dir = os.path.join(out, "chunks")
    manifest = os.path.join(out, "study.json")
    h = _config_hash(config)
    if os.path.exists(manifest):
        with open(manifest) as fh:
            old = json.load(fh)
        if old.get("hash") != h:
            raise ValueError(f"{out} holds a different study (settings differ); "
                             "choose another output directory")
        if not resume and os.path.isdir(chunk_dir):
            for name in os.listdir(chunk_dir):
                os.remove(os.path.join(chunk_dir, name))
    os.makedirs(chunk_dir, exist_ok=True)
    with open(manifest if jax.process_index() == 0 else os.devnull, "w") as fh:
        json.dump({"hash": h, "config": config}, fh, indent=1, default=str)
    return chunk_dir


def _save_npz(path: str, arrays: dict) -> None:
    if jax.process_index() != 0:  # several hosts: one writer (the directory must be shared)
        return
    tmp = path + ".part"
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    os.replace(tmp, path)  # atomic: a chunk file is either complete or absent


def _run_chunk(idx, sampler, nominal, fields, key, dtype, controller, initial_state, outcomes,
               n_steps, dt, plant_model, smoothing, integrator, n_keep, path_every,
               max_wheel_rate, tau_max):
    draws = sample_params(sampler, key, idx, dtype)
    p = nominal.replace(**draws)
    valid = np.ones(len(idx), bool)
    for name in fields:
        v = np.asarray(getattr(p, name))
        bad = ~(v > 0) if name != "f" else ~(v >= 0)
        valid &= ~bad.reshape(len(idx), -1).any(axis=1) if v.ndim else ~bool(bad)
    if not valid.all():  # integrate invalid draws with nominal values; flagged INVALID below
        p = nominal.replace(**{
            n: jnp.where(jnp.asarray(valid).reshape((-1,) + (1,) * (jnp.ndim(draws[n]) - 1)),
                         draws[n], jnp.asarray(getattr(nominal, n), dtype))
            for n in draws
        })
    keys = robot_keys(key, idx)
    axes = _axes(p, len(idx))
    if isinstance(controller, ComputedTorque):
        tau = controller  # one controller for all robots (its leaves are shared)
    else:
        tau = jax.vmap(controller, (0, axes))(keys, p)
    state0 = jax.vmap(initial_state, (0, axes))(keys, p)
    res = rollout(
        p, state0, tau, dt, n_steps, n_robots=len(idx), model=plant_model, smoothing=smoothing,
        integrator=integrator, summaries=outcomes, n_paths=n_keep, path_every=path_every,
        max_wheel_rate=max_wheel_rate,
    )
    status = np.asarray(res.status).copy()
    if "peak_torque" in res.summaries and math.isfinite(tau_max):
        hit = np.asarray(res.summaries["peak_torque"]) >= tau_max * (1 - 1e-6)
        status[(status == OK) & hit] = LIMIT
    status[~valid] = INVALID
    piece = {"robot": np.asarray(idx, np.int64)}
    piece |= {n: np.asarray(draws[n]) for n in fields}
    piece |= {k: np.asarray(v) for k, v in res.summaries.items()}
    piece |= {"peak_wheel_rate": np.asarray(res.peak_wheel_rate), "status": status,
              "x_S": np.asarray(res.final.x_S), "y_S": np.asarray(res.final.y_S),
              "beta": np.asarray(res.final.beta),
              "paths": np.asarray(res.paths), "t_paths": np.asarray(res.t_paths)}
    return piece


def _axes(p, n):
    return jax.tree.map(lambda x: 0 if jnp.ndim(x) >= 1 and jnp.shape(x)[0] == n else None, p)
