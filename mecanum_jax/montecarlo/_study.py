"""Monte Carlo studies: sample robots, run them in memory-bounded chunks, summarise.

[`run_study`][mecanum_jax.montecarlo.run_study] runs the robots in chunks of ``chunk_size`` through
[`rollout`][mecanum_jax.montecarlo.rollout] (the structure-of-arrays batched integrator, sharded over all devices),
writes each chunk to ``DIR/chunks/chunk_NNNNN.npz`` when it finishes (an interrupted study resumes where it stopped;
``_store.py`` keeps studies from mixing) and finally ``DIR/robots.npz`` (per-robot parameters,
outcomes, status), ``DIR/paths.npz`` (decimated paths of the first robots) and
``DIR/summary.json`` (quantiles with bootstrap standard errors, ``_statistics.py``). No full
time history is ever held. Robot i's draws come from ``fold_in(key, i)`` (``_sampling.py``), so
no robot depends on the chunk size.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax import OptionError
from mecanum_jax.internal import Progress, check_int, check_output, check_positive, check_range

from ._controller import ComputedTorque, reference_state
from ._options import Plant, SavePaths, deprecated
from ._reference import Line
from ._sampling import NON_NEGATIVE, FitSampler, robot_keys, sample_params, sampled_fields
from ._segments import rollout_segments
from ._statistics import INVALID, LIMIT, OK, summarise
from ._store import ChunkStore, save_npz, save_text
from ._summaries import PEAK_TORQUE, Summary, heading_error, position_error
from ._tiling import cdiv

__all__ = ["FitSampler", "StudyResult", "default_outcomes", "run_study"]


@dataclasses.dataclass
class StudyResult:
    """What [`run_study`][mecanum_jax.montecarlo.run_study] returns (and writes to ``out``).

    Attributes:
        robots: ``{name: (N,) array}``: ``robot``, the sampled parameter fields, every outcome,
            ``peak_wheel_rate``, ``status``, final ``x_S``, ``y_S``, ``beta``.
        summary: ``{outcome: quantiles(...)}`` over every robot that neither diverged nor had
            invalid draws (``summarise``), plus ``status_counts`` and ``excluded``.
        t_paths: (n_saved,) times of the saved poses [s].
        paths: ``(n_saved, n_paths, 3)`` poses ``[x_S, y_S, beta]`` [m, m, rad] of the first robots.
        out: the output directory (or None).
    """

    robots: dict
    summary: dict
    t_paths: np.ndarray
    paths: np.ndarray
    out: str | None


def default_outcomes(reference) -> tuple[Summary, ...]:
    """Path deviation (max over time), final position and heading errors, peak torque.

    Args:
        reference: the path the robots track ([`Line`][mecanum_jax.montecarlo.Line], ...).

    Returns:
        The [`Summary`][mecanum_jax.montecarlo.Summary] outcomes a study computes by default.
    """
    return (
        position_error(reference, "path_deviation", "max"),
        position_error(reference, "final_position_error", "final"),
        heading_error(reference, "final_heading_error", "final"),
        heading_error(reference, "heading_deviation", "max"),
        PEAK_TORQUE,
    )


def _devices() -> str:
    """The devices a study runs on, as its settings name them (``"2 x cpu"``)."""
    devices = jax.devices()
    return f"{len(devices)} x {devices[0].platform}"


def _name(fn) -> str | None:
    """How a user function is named in the study's identity (its code is not hashed)."""
    if fn is None:
        return None
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', type(fn).__name__)}"


_PLANT0, _SAVE20 = Plant(), SavePaths(n=20)  # frozen defaults
_PLANT = ("plant_model", "smoothing", "integrator", "max_wheel_rate")
_CTRL = {"controller_model": "model", "feedback": "feedback", "tau_max": "tau_max", "kp": "kp", "kd": "kd"}
_MOVED = ({"plant_model": "plant=Plant(model=...)"}
          | {k: f"plant=Plant({k}=...)" for k in _PLANT[1:]}
          | {k: f"controller=ComputedTorque({v}=...)" for k, v in _CTRL.items()}
          | {"n_paths": "save=SavePaths(n=...)", "path_every": "save=SavePaths(every=...)"})


def _legacy(plant, controller, save, old):
    """The option objects from the deprecated keywords of the previous release."""
    old = deprecated("run_study", old, _MOVED)
    if any(k in old for k in _PLANT):
        plant = dataclasses.replace(plant, **{("model" if k == "plant_model" else k): old[k]
                                              for k in _PLANT if k in old})
    ctrl = {v: old[k] for k, v in _CTRL.items() if k in old}
    if ctrl:
        if controller is not None and not isinstance(controller, ComputedTorque):
            raise OptionError("controller", _name(controller), "is a user function: give "
                              f"{', '.join(k for k in _CTRL if k in old)} to it, not to run_study")
        controller = dataclasses.replace(controller or ComputedTorque(None, None), **ctrl)
    if "n_paths" in old or "path_every" in old:
        save = SavePaths(old.get("n_paths", save.n), old.get("path_every", save.every))
    return plant, controller, save


def _check(n_robots, duration, dt, seed, chunk_size, plant, ctrl, save):
    n_robots = check_int("n_robots", n_robots, 1)
    check_positive("duration", duration)
    check_positive("dt", dt)
    check_int("seed", seed, 0, 2**32 - 1)
    check_int("chunk_size", chunk_size, 1)
    check_int("save.n", save.n, 0)
    if not float(plant.max_wheel_rate) > 0:
        raise OptionError("max_wheel_rate", plant.max_wheel_rate, "must be > 0 (inf: no limit)")
    if isinstance(ctrl, ComputedTorque):
        check_range("kp", ctrl.kp, 0.0)
        check_range("kd", ctrl.kd, 0.0)
        if not float(np.min(ctrl.tau_max)) > 0:
            raise OptionError("tau_max", ctrl.tau_max, "must be > 0 (inf: no limit)")
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise OptionError("duration", duration, f"must be at least one step of dt = {dt}")
    return n_robots, n_steps


def run_study(
    n_robots: int, sampler, *, duration: float = 10.0, dt: float = 1e-3, seed: int = 0,
    reference=None, controller: ComputedTorque | Callable | None = None,
    initial_state: Callable | None = None, outcomes: Sequence[Summary] | None = None,
    plant: Plant = _PLANT0, dtype=jnp.float32, chunk_size: int = 10_000,
    save: SavePaths = _SAVE20, out: str | None = None, resume: bool = True,
    progress: bool | None = None, on_chunk: Callable | None = None, n_boot: int = 200,
    label: str = "", **old,
) -> StudyResult:
    """Run a Monte Carlo study of ``n_robots`` robots in chunks.

    Args:
        n_robots: number of robots N.
        sampler: [`ParamSampler`][mecanum_jax.montecarlo.ParamSampler],
            [`FitSampler`][mecanum_jax.montecarlo.FitSampler] or any object with ``nominal``, ``names`` and a pure
            ``draw(key, dtype) -> {field: scalar}``.
        duration: simulated time [s].
        dt: RK4 step [s].
        seed: robot i's draws come from ``fold_in(key(seed), i)``; 0 .. 2**32 - 1.
        reference: the path to track (default: the controller's, else the Section 5
            [`Line`][mecanum_jax.montecarlo.Line]).
        controller: a [`ComputedTorque`][mecanum_jax.montecarlo.ComputedTorque] shared by every robot (a ``None`` ``p``
            or ``reference`` is filled with the sampler's nominal parameters and the study's
            reference; default ``ComputedTorque(None, None)``: gains 5 and 50 1/s, no torque
            limit, the printed model), or a function ``controller(key, p_robot) -> tau`` giving
            robot i's torque, a pytree callable ``tau(t, state)`` (vmapped: its array leaves
            become per robot). A robot whose peak torque reaches the ``ComputedTorque``'s
            ``tau_max`` gets status ``LIMIT``.
        initial_state: ``initial_state(key, p_robot) -> State``; default the reference's set
            state at t = 0 for the nominal model.
        outcomes: per-robot [`Summary`][mecanum_jax.montecarlo.Summary] list (default
            [`default_outcomes`][mecanum_jax.montecarlo.default_outcomes]).
        plant: the simulated robots' model, friction smoothing, integrator and divergence
            limit ([`Plant`][mecanum_jax.montecarlo.Plant]).
        dtype: float32 (fast; enough for spreads) or float64 (needs ``jax_enable_x64``).
        chunk_size: robots per chunk (bounds memory; no robot's result depends on it).
        save: keep decimated paths of robots 0 .. ``save.n - 1`` ([`SavePaths`][mecanum_jax.montecarlo.SavePaths]).
        out: output directory; chunks are written as they finish. None keeps all in memory.
        resume: reuse finished chunks of the same study found in ``out``.
        progress: print a progress bar (default: when stderr is a terminal).
        on_chunk: ``on_chunk(chunk_index, n_chunks)`` called after each chunk is saved.
        n_boot: bootstrap resamples for the quantile error bars.
        label: free text stored with the study (part of its identity for resuming).
        **old: the keywords of the previous release (``plant_model``, ``controller_model``,
            ``feedback``, ``tau_max``, ``kp``, ``kd``, ``smoothing``, ``integrator``,
            ``max_wheel_rate``, ``n_paths``, ``path_every``), deprecated.

    Returns:
        A [`StudyResult`][mecanum_jax.montecarlo.StudyResult].

    Raises:
        OptionError: bad options, or ``out`` holds a different study.
        OutputError: ``out`` cannot be written (checked before anything is computed).

    Examples:
        64 robots whose A, B, C, f are spread around the paper's, tracking a line for 0.5 s:

        >>> import jax.numpy as jnp
        >>> import mecanum_jax as mj
        >>> from mecanum_jax import montecarlo as mc
        >>> sampler = mc.parse_spread("A=10%,B=10%,C=10%,f=30%", mj.ModelParams.paper())
        >>> ctrl = mc.ComputedTorque(None, mc.Line(), kp=5.0, kd=50.0, tau_max=0.5)
        >>> res = mc.run_study(64, sampler, duration=0.5, controller=ctrl, plant=mc.Plant(model="rolling"),
        ...                    save=mc.SavePaths(n=4), dtype=jnp.float32, progress=False)
        >>> res.summary["status_counts"]
        {'ok': 64}
    """
    plant, controller, save = _legacy(plant, controller, save, old) if old else (plant, controller, save)
    dtype = jnp.dtype(dtype)
    if dtype not in (jnp.float32, jnp.float64):
        raise OptionError("dtype", str(dtype), "must be float32 or float64")
    if dtype == jnp.float64 and not jax.config.jax_enable_x64:
        raise OptionError("dtype", "float64", "needs jax.config.update('jax_enable_x64', True) at startup")
    controller = ComputedTorque(None, None) if controller is None else controller
    n_robots, n_steps = _check(n_robots, duration, dt, seed, chunk_size, plant, controller, save)
    if out is not None:
        check_output(out, what="out", directory=True)
    path_every = max(1, n_steps // 200) if save.every is None else check_int("save.every", save.every, 1)
    while n_steps % path_every:
        path_every -= 1
    chunk_size = min(int(chunk_size), n_robots)
    n_chunks = cdiv(n_robots, chunk_size)
    nominal = sampler.nominal.astype(dtype)
    shared = isinstance(controller, ComputedTorque)
    if reference is None:
        reference = controller.reference if shared and controller.reference is not None else Line()
    reference = jax.tree.map(lambda x: jnp.asarray(x, dtype), reference)
    tau_max = math.inf
    if shared:  # one controller for all robots (its leaves are shared)
        controller = dataclasses.replace(
            controller, p=(nominal if controller.p is None else controller.p.astype(dtype)),
            reference=reference if controller.reference is None else controller.reference)
        controller = jax.tree.map(lambda x: jnp.asarray(x, dtype), controller)
        tau_max = float(np.min(controller.tau_max))
    if initial_state is None:
        s_nom = reference_state(nominal, reference, 0.0, dtype)

        def initial_state(key, p_robot):
            return s_nom

    outcomes = default_outcomes(reference) if outcomes is None else tuple(outcomes)
    settings = {
        "n_robots": n_robots, "chunk_size": chunk_size, "seed": seed, "duration": duration,
        "dt": dt, "plant": dataclasses.asdict(plant), "dtype": dtype.name,
        "controller": repr(controller) if shared else _name(controller),
        "sampler": sampler.describe(), "reference": repr(reference),
        "nominal": {f.name: np.asarray(getattr(sampler.nominal, f.name)).tolist()
                    for f in dataclasses.fields(sampler.nominal)},
        "outcomes": [s.name for s in outcomes], "n_paths": save.n, "path_every": path_every,
        "label": label, "initial_state": _name(initial_state),
        # results agree across device counts only to round-off, so they are part of the settings
        "devices": _devices(),
    }
    store = ChunkStore(out, settings, resume) if out is not None else None
    key = jax.random.key(seed)
    prog = Progress(sys.stderr.isatty() if progress is None else progress)
    n_keep = min(save.n, chunk_size)
    pieces, paths, t_paths = [], None, None
    ctx = _Chunk(sampler, nominal, sampled_fields(sampler), key, dtype, controller, shared,
                 initial_state, outcomes, n_steps, dt, plant, n_keep, path_every, tau_max)
    for c in range(n_chunks):
        piece = store.load(c) if store else None
        if piece is None:
            lo = c * chunk_size
            idx = np.minimum(np.arange(lo, lo + chunk_size), n_robots - 1)  # pad the last chunk
            piece = _run_chunk(idx, ctx)
            n_real = min(chunk_size, n_robots - lo)
            piece = {k: (v[:n_real] if k not in ("paths", "t_paths") else v) for k, v in piece.items()}
            if lo >= save.n:
                piece.pop("paths"), piece.pop("t_paths")
            if store:
                store.save(c, piece)
        if "paths" in piece:
            p_new = piece.pop("paths")[:, : max(0, save.n - c * chunk_size)]
            t_paths = piece.pop("t_paths")
            paths = p_new if paths is None else np.concatenate([paths, p_new], axis=1)
        pieces.append(piece)
        prog.update((c + 1) / n_chunks, f"{c + 1}/{n_chunks} chunks, {min((c + 1) * chunk_size, n_robots)} robots")
        if on_chunk is not None:
            on_chunk(c, n_chunks)
    robots = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
    summary = summarise(robots, [s.name for s in outcomes] + ["peak_wheel_rate"], n_boot)
    paths = np.zeros((0, 0, 3)) if paths is None else paths
    t_paths = np.zeros((0,)) if t_paths is None else t_paths
    if out is not None:
        save_npz(store.out / "robots.npz", robots)
        save_npz(store.out / "paths.npz", {"t": t_paths, "paths": paths})
        save_text(store.out / "summary.json",
                  json.dumps({"config": settings, "summary": summary}, indent=1, default=str))
    return StudyResult(robots, summary, t_paths, paths, out)


@dataclasses.dataclass(frozen=True)
class _Chunk:
    """What every chunk of a study is computed with."""

    sampler: object
    nominal: object
    fields: tuple
    key: object
    dtype: object
    controller: object
    shared: bool
    initial_state: Callable
    outcomes: tuple
    n_steps: int
    dt: float
    plant: Plant
    n_keep: int
    path_every: int
    tau_max: float


def _valid(p, fields, n) -> np.ndarray:
    """Robots whose drawn fields are all > 0 (>= 0 for the friction fields)."""
    valid = np.ones(n, bool)
    for name in fields:
        v = np.asarray(getattr(p, name))
        bad = ~(v >= 0) if name in NON_NEGATIVE else ~(v > 0)
        valid &= ~bad.reshape(n, -1).any(axis=1) if v.ndim else ~bool(bad)
    return valid


def _run_chunk(idx, ctx: _Chunk) -> dict:
    draws = sample_params(ctx.sampler, ctx.key, idx, ctx.dtype)
    p = ctx.nominal.replace(**draws)
    valid = _valid(p, ctx.fields, len(idx))
    if not valid.all():  # integrate invalid draws with nominal values; flagged INVALID below
        p = ctx.nominal.replace(**{
            n: jnp.where(jnp.asarray(valid).reshape((-1,) + (1,) * (jnp.ndim(draws[n]) - 1)),
                         draws[n], jnp.asarray(getattr(ctx.nominal, n), ctx.dtype))
            for n in draws
        })
    keys = robot_keys(ctx.key, idx)
    axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) >= 1 and jnp.shape(x)[0] == len(idx) else None, p)
    tau = ctx.controller if ctx.shared else jax.vmap(ctx.controller, (0, axes))(keys, p)
    state0 = jax.vmap(ctx.initial_state, (0, axes))(keys, p)
    # in segments of a fixed number of steps: a study of another duration compiles nothing new
    res = rollout_segments(
        p, state0, tau, ctx.dt, ctx.n_steps, n_robots=len(idx), model=ctx.plant.model,
        smoothing=ctx.plant.smoothing, integrator=ctx.plant.integrator, summaries=ctx.outcomes,
        n_paths=ctx.n_keep, path_every=ctx.path_every, max_wheel_rate=ctx.plant.max_wheel_rate,
    )
    status = np.asarray(res.status).copy()
    if "peak_torque" in res.summaries and math.isfinite(ctx.tau_max):
        hit = np.asarray(res.summaries["peak_torque"]) >= ctx.tau_max * (1 - 1e-6)
        status[(status == OK) & hit] = LIMIT
    status[~valid] = INVALID
    piece = {"robot": np.asarray(idx, np.int64)}
    piece |= {n: np.asarray(draws[n]) for n in ctx.fields}
    piece |= {k: np.asarray(v) for k, v in res.summaries.items()}
    piece |= {"peak_wheel_rate": np.asarray(res.peak_wheel_rate), "status": status,
              "x_S": np.asarray(res.final.x_S), "y_S": np.asarray(res.final.y_S),
              "beta": np.asarray(res.final.beta),
              "paths": np.asarray(res.paths), "t_paths": np.asarray(res.t_paths)}
    return piece

