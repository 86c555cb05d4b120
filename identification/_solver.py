"""The refinement stage: the groups' windows stacked into one problem, and the optimiser on it.

``stack`` pads every group to the same number of windows and builds the ``_lm.Problem`` arrays;
`Solver` holds the iterate (fit coordinates ``z`` and window start states ``X0`` of every
group) and runs Levenberg-Marquardt (``_lm``) or an optax method on it. The jitted updates live
at module level keyed on the static `Spec` (and the method), so
they compile once per fit structure: a second fit with the same structure, or the next
continuation stage (the sharpness is a traced leaf), reuses the compiled code.

Shape buckets: the Levenberg-Marquardt programs see one chunk of windows at a time (the global
blocks are sums over windows, accumulated chunk by chunk), and the windows are padded to a whole
number of chunks. The chunk sizes form a geometric series (`SIZES`, ratio ``2**(1/4)``:
at most 19% padding). `choose_chunk` takes the smallest size that holds all windows in one
chunk if its programs were compiled before (in this process, or traced in the command-line
program's cache), else an earlier fit's size that cuts the windows into at most
`MAX_CHUNKS` chunks with at most `MAX_PADDING` times the windows, else the one-chunk
size (compiled now): a log of another duration runs the programs an earlier log compiled. A
padding window has no data (zero weight, zero residuals and Jacobian, identity ``H_ll``) and
adds exact zeros to every sum, so the result is the unpadded fit's up to the order of additions.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax.internal import Progress, cached_jit, model_of

from . import _lm
from ._data import Windows
from ._model import Spec
from ._params import positive
from ._setup import Setup

LAMBDA0 = 1e-3
BUCKET_RATIO = 2**0.25  # chunk sizes: a geometric series, at most 19% padding in one chunk
SIZES = tuple(sorted({math.ceil(4 * BUCKET_RATIO**k - 1e-9) for k in range(80)}))  # 4, 5, 6, ...
MAX_CHUNKS = 4  # an earlier fit's chunk size is reused for up to this many chunks...
MAX_PADDING = 2.5  # ...and up to this many times the windows (half the duration: 2 x 1.19)
_USED: dict[tuple, set[int]] = {}  # chunk sizes compiled in this process, per fit structure
TRACES = {"ne": 0, "optax": 0}  # trace counts of the jitted updates (tests; chex-style)


def padded_windows(W: int, chunk: int) -> int:
    """Windows after padding: ``W`` rounded up to a whole number of chunks."""
    return max(chunk, -(-W // chunk) * chunk)


def _structure(spec: Spec, G: int, F: int) -> tuple:
    return (spec, G, F, bool(jax.config.jax_enable_x64))


def _ne_args(spec: Spec, G: int, F: int, C: int) -> tuple:
    """Argument shapes of ``_ne_batched`` for chunks of ``C`` windows (float64)."""
    f = lambda *shape: jax.ShapeDtypeStruct((G, *shape), np.float64)  # noqa: E731
    P, L, nx = len(spec.names), spec.L, spec.nx
    pr = _lm.Problem(y=f(C, L, 4), tau=f(C, L + 1, 4), weight=f(C, L), pad=f(C), refs=f(P),
                     fixed=f(F), geo=f(5), z_prior=f(P), prior_prec=f(P, P), dt=f(), sharp=f())
    return f(P), f(C, nx), pr, (f(P, P), f(P), f())


def choose_chunk(W: int, spec: Spec, G: int, F: int) -> int:
    """Windows per chunk for ``W`` windows (module docstring: shape buckets)."""
    key = _structure(spec, G, F)
    used = _USED.get(key, set())

    def known(C: int) -> bool:
        return C in used or _ne_batched.stored(*_ne_args(spec, G, F, C), spec=spec)

    return pick_chunk(W, known)


def pick_chunk(W: int, known) -> int:
    """The chunk size for ``W`` windows: the smallest of `SIZES` that holds them all if
    ``known(size)`` (its programs compiled or traced before), else a known size that cuts them
    into at most `MAX_CHUNKS` chunks of at most `MAX_PADDING` times the windows
    (fewest padded windows first), else the one-chunk size. Shared with the calibration."""
    own = next(C for C in SIZES if C >= W)
    if known(own):
        return own
    fits = [(-(-W // C) * C, -(-W // C), C) for C in SIZES
            if -(-W // C) <= MAX_CHUNKS and -(-W // C) * C <= MAX_PADDING * W and C != own]
    for _, _, C in sorted(fits):  # fewest padded windows first, then fewest chunks
        if known(C):
            return C
    return own


def stack(win: list[Windows], setups: list[Setup], names, model: str, g: float, chunk: int):
    """Stack the groups' windows (padded to equal counts, a whole number of chunks of ``chunk``
    windows) into the fields of one ``_lm.Problem`` (lists over groups) and the start states
    ``X0`` of every group."""
    Wmax = padded_windows(max(w.y.shape[0] for w in win), chunk)
    fields = {k: [] for k in _lm.Problem._fields if k not in ("dt", "sharp")}
    X0s = []
    for w, s in zip(win, setups, strict=True):
        n = w.y.shape[0]
        padn = Wmax - n

        def pad(a, padn=padn):
            return np.concatenate([a, np.zeros((padn,) + a.shape[1:])]) if padn else a

        fields["y"].append(pad(w.y))
        fields["tau"].append(pad(w.tau))
        fields["weight"].append(pad(w.weight))
        fields["pad"].append(np.concatenate([np.zeros(n), np.ones(padn)]))
        fields["refs"].append(np.array([s.ref(nm) for nm in names]))
        fields["z_prior"].append(np.array([0.0 if positive(nm) else s.start[nm] / s.scales[nm]
                                           for nm in names]))
        fields["prior_prec"].append(np.eye(len(names)) / _lm.PRIOR_LOG_STD**2)
        fields["fixed"].append(np.array(list(s.fixed.values()), float))
        gm = s.geometry
        fields["geo"].append(np.array([gm["R"], gm["r"], gm["sx"], gm["sy"], g], float))
        X0 = pad(w.x0)
        X0 = model_of(model).state_coordinates(X0)
        X0s.append(X0)
    return fields, X0s


def _ne_one(z, X0, pr, spec):
    r, J = _lm.linearize(z, X0, pr, spec)
    return (*_lm.chunk_normal_equations(r, J, pr.pad, len(spec.names)), r, J)


def _select(ok, a, b):
    """a where ok (per group, leading axis) else b."""
    return jnp.where(ok.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)


def _add(a, b):
    return jax.tree.map(jnp.add, a, b)


# One Levenberg-Marquardt iteration of every group (G leading) is, per chunk of windows, the
# Schur reduction, the back-substitution, the Jacobian at the trial point and the selection of
# the accepted state, and once the global step and the acceptance: programs of fixed shapes.
# traces kept on disk when the command-line program turns its cache on (_trace_cache.py): the
# Jacobian's vmap-of-jvp through the integrator takes longer to trace than a fit takes to run
@functools.partial(cached_jit, static_argnames=("spec",))
def _ne_batched(z, X0, pr, acc, spec):
    """Global blocks (added to ``acc``), window blocks, residuals and Jacobian of one chunk."""
    TRACES["ne"] += 1
    glob, local, r, J = jax.vmap(functools.partial(_ne_one, spec=spec))(z, X0, pr)
    return _add(acc, glob), local, r, J


@cached_jit
def _lm_reduce(local, lam, acc):
    """One chunk's Schur complement parts (added to ``acc``) and its per-window solves."""
    red, aux = jax.vmap(_lm.chunk_schur)(local, lam)
    return _add(acc, red), aux


@cached_jit
def _lm_step(z, glob, red, lam, prior_prec, z_prior):
    """The damped global steps, the trial points and the global part of the predicted decrease."""
    dz, pred = jax.vmap(_lm.global_step)(z, glob, red, lam, prior_prec, z_prior)
    return z + dz, dz, pred


@cached_jit
def _lm_back(aux, local, dz, X0, pred):
    """One chunk's trial start states; its part of the predicted decrease added to ``pred``."""
    X0_t, part = jax.vmap(_lm.chunk_back)(aux, local, dz, X0)
    return X0_t, pred + part


@cached_jit
def _lm_accept(z, glob, z_t, glob_t, dz, pred, lam, done, rtol, prior_prec, z_prior):
    """Acceptance, Nielsen's damping update on success and fourfold on failure, convergence;
    groups already ``done`` keep their iterate and damping. Also the progress numbers."""
    cost = jax.vmap(_lm.total_cost)
    c_old, c_new = cost(z, glob, prior_prec, z_prior), cost(z_t, glob_t, prior_prec, z_prior)
    ok = jnp.isfinite(c_new) & (c_new < c_old) & ~done
    rel = (c_old - c_new) / jnp.maximum(c_old, 1e-300)
    rho = (c_old - c_new) / jnp.maximum(pred, 1e-300)
    z = _select(ok, z_t, z)
    glob = jax.tree.map(functools.partial(_select, ok), glob_t, glob)
    c = jnp.where(ok, c_new, c_old)
    shrink = jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * jnp.clip(rho, 0, 1) - 1.0) ** 3)
    lam = jnp.where(ok, jnp.maximum(lam * shrink, 1e-12), jnp.where(done, lam, lam * 4.0))
    step_small = jnp.max(jnp.abs(dz), axis=1) < 1e-12
    done = done | (ok & (rel < rtol)) | (lam > 1e10) | (~ok & step_small)
    return ok, z, glob, lam, done, (jnp.sum(c), jnp.max(lam), jnp.all(done), jnp.max(jnp.where(ok, rel, jnp.inf)))


@cached_jit
def _lm_keep(ok, new, old):
    """One chunk's accepted state: ``new`` where the group's step was accepted, else ``old``."""
    return jax.tree.map(functools.partial(_select, ok), new, old)


@functools.partial(cached_jit, static_argnames=("spec",))
def _cost_batched(z, X0, pr, spec):
    return jax.vmap(functools.partial(_lm.cost, spec=spec))(z, X0, pr)


def _optax_method(method: str):
    import optax

    return optax.lbfgs() if method == "lbfgs" else optax.adam(1e-2)


@functools.partial(jax.jit, static_argnames=("spec", "method"))
def _optax_update(x, state, pr, scale, spec, method):
    """One optax step on the stacked loss (``x`` = z and the flattened X0 of every group)."""
    import optax

    TRACES["optax"] += 1
    G, P = x.shape[0], len(spec.names)
    shapeX = (pr.y.shape[1], spec.nx)

    def loss(x):
        X0 = x[:, P:].reshape((G,) + shapeX)
        return jnp.sum(_cost_batched(x[:, :P], X0, pr, spec=spec)) / scale

    opt = _optax_method(method)
    if method == "lbfgs":
        v, gr = optax.value_and_grad_from_state(loss)(x, state=state)
        u, state = opt.update(gr, state, x, value=v, grad=gr, value_fn=loss)
    else:
        v, gr = jax.value_and_grad(loss)(x)
        u, state = opt.update(gr, state, x)
    return optax.apply_updates(x, u), state, v


@dataclasses.dataclass
class Solver:
    """The optimiser's state on the stacked problem.

    Attributes:
        fields: the ``_lm.Problem`` arrays as lists over groups (``stack``).
        spec: the fit's static structure. method: 'lm', 'lbfgs' or 'adam'. dt: sample period.
        z: (G, P) fit coordinates. X0c: the window start states, one (G, chunk, nx) array per
            chunk of windows (``X0``: all of them, (G, W, nx), NumPy). chunk: windows per chunk.
        iterations: iterations run so far. converged: whether the last stage converged.
        paused: where a run stopped at its ``pause`` (the damping, the run's iterations and the
            relative cost decrease of its last step), so
            that `resume` goes on as if it had not stopped; None otherwise.
        residuals: after a Levenberg-Marquardt run, the residuals at its iterate, one
            (G, chunk, n) array per chunk (what `linearize` gives, without evaluating
            them again); None otherwise.
    """

    fields: dict[str, list]
    spec: Spec
    method: str
    dt: float
    z: jax.Array
    X0c: tuple
    chunk: int
    iterations: int = 0
    converged: bool = False
    paused: tuple | None = None
    residuals: tuple | None = None

    @classmethod
    def create(cls, fields, X0s, spec: Spec, method: str, dt: float, chunk: int) -> Solver:
        # device_put, not jnp.asarray: a transfer, not one small compiled program per array
        _USED.setdefault(_structure(spec, len(X0s), len(fields["fixed"][0])), set()).add(chunk)
        return cls(fields, spec, method, float(dt), jax.device_put(np.stack(fields["z_prior"])),
                   _split(np.stack(X0s), chunk), chunk)

    @property
    def X0(self) -> np.ndarray:
        """(G, W, nx) window start states (padding windows included)."""
        return np.concatenate([np.asarray(x) for x in self.X0c], axis=1)

    def problem(self, sharp: float, tau=None) -> _lm.Problem:
        """The stacked problem at friction sharpness ``sharp`` (optionally another effort), as
        NumPy arrays (``_chunks`` puts it on the device chunk by chunk)."""
        G = len(self.fields["y"])
        pr = {k: np.stack(v) for k, v in self.fields.items()}
        if tau is not None:
            pr["tau"] = np.asarray(tau)
        dtype = pr["y"].dtype
        return _lm.Problem(dt=np.full((G,), self.dt, dtype), sharp=np.full((G,), sharp, dtype), **pr)

    def _linearize(self, z, X0c, chunks, keep: bool = False, keep_r: bool = False):
        """Summed global blocks and per-chunk window blocks (and residuals, Jacobians)."""
        G, P = z.shape
        acc = _zeros_like_glob(G, P, z.dtype)
        local, rs, Js = [], [], []
        for X0, pr in zip(X0c, chunks, strict=True):
            acc, loc, r, J = _ne_batched(z, X0, pr, acc, spec=self.spec)
            local.append(loc)
            if keep or keep_r:
                rs.append(r)
            if keep:
                Js.append(J)
        return acc, local, rs, Js

    def linearize(self, pr: _lm.Problem):
        """Residuals (G, W, n) and Jacobian (G, W, n, P + nx) at the current iterate (NumPy)."""
        _, _, rs, Js = self._linearize(self.z, self.X0c, _chunks(pr, self.chunk), keep=True)
        return (np.concatenate([np.asarray(r) for r in rs], axis=1),
                np.concatenate([np.asarray(J) for J in Js], axis=1))

    def lock(self, sharp: float) -> np.ndarray:
        """Lock the directions the log does not determine at the start; returns (G,) counts."""
        glob, local, _, _ = self._linearize(self.z, self.X0c, _chunks(self.problem(sharp), self.chunk))
        Hgg = np.asarray(glob[0])  # data only
        Hgl = np.concatenate([np.asarray(lc[0]) for lc in local], axis=1)
        Hll = np.concatenate([np.asarray(lc[1]) for lc in local], axis=1)
        P = len(self.spec.names)
        precs, counts = [], []
        for gi in range(self.z.shape[0]):
            info = Hgg[gi] - np.einsum("wpx,wxq->pq", Hgl[gi],
                                       np.linalg.solve(Hll[gi], np.swapaxes(Hgl[gi], 1, 2)))
            prec, weak, _ = _lm.lock_precision(info, P, _lm.LOCK_REL_STD, _lm.LOCK_STD)
            precs.append(prec)
            counts.append(int(np.sum(np.asarray(weak))))
        self.fields["prior_prec"] = precs
        return np.array(counts)

    def with_substeps(self, n_sub: int) -> Solver:
        """The same iterate with another RK4 substep count (another compiled structure)."""
        spec = dataclasses.replace(self.spec, n_sub=n_sub)
        _USED.setdefault(_structure(spec, self.z.shape[0], len(self.fields["fixed"][0])),
                         set()).add(self.chunk)
        return dataclasses.replace(self, spec=spec)

    def values(self) -> list[dict[str, float]]:
        """Physical values of all parameters of each group (NumPy)."""
        out = []
        z = np.asarray(self.z)
        for gi in range(z.shape[0]):
            refs = self.fields["refs"][gi]
            v = {n: float(refs[i] * (np.exp(z[gi, i]) if lg else z[gi, i]))
                 for i, (n, lg) in enumerate(zip(self.spec.names, self.spec.is_log, strict=True))}
            v.update({n: float(self.fields["fixed"][gi][j]) for j, n in enumerate(self.spec.fixed)})
            out.append(v)
        return out

    def run(self, sharp: float, max_iter: int, rtol: float, prog: Progress, label: str,
            history: list[float], pause: float | None = None) -> None:
        """Iterate at sharpness ``sharp`` until converged or ``max_iter``; with ``pause``
        (Levenberg-Marquardt, one group), stop early at an accepted step that lowers the cost by
        less than that fraction, keeping what `resume` needs to go on to ``rtol``."""
        self.paused = self.residuals = None
        if self.method == "lm":
            self._run_lm(sharp, max_iter, rtol, prog, label, history, pause=pause)
        else:
            self._run_optax(sharp, max_iter, max(rtol, pause or 0.0), prog, label, history)

    def resume(self, sharp: float, max_iter: int, rtol: float, prog: Progress, label: str,
               history: list[float], pause: float | None = None) -> None:
        """Go on with a run that stopped at its ``pause``: the iterates of one run to ``rtol``
        (the same run, to the last bit), pausing again at ``pause``; nothing where it did not
        pause, or where the step it paused at already lowered the cost by less than ``pause``."""
        if self.paused is not None:
            lam, it, rel = self.paused
            if pause is not None and rel < pause:
                return
            self.paused = self.residuals = None
            self._run_lm(sharp, max_iter, rtol, prog, label, history, pause=pause, lam=lam, first=it + 1)

    def _run_lm(self, sharp, max_iter, rtol, prog, label, history, pause=None, lam=None, first=1):
        chunks = _chunks(self.problem(sharp), self.chunk)
        prior_prec, z_prior = chunks[0].prior_prec, chunks[0].z_prior
        G, P = self.z.shape
        z, X0c = self.z, list(self.X0c)
        if lam is None:
            lam = jax.device_put(np.full((G,), LAMBDA0, z.dtype))  # not weakly typed: one trace
        done = jax.device_put(np.zeros((G,), bool))
        red0 = jax.device_put((np.zeros((G, P, P), z.dtype), np.zeros((G, P), z.dtype)))
        glob, local, rs, _ = self._linearize(z, X0c, chunks, keep_r=True)
        rtol = jax.device_put(np.asarray(rtol, z.dtype))
        self.converged = False
        for it in range(first, max_iter + 1):
            red, aux = red0, []
            for loc in local:
                red, a = _lm_reduce(loc, lam, red)
                aux.append(a)
            z_t, dz, pred = _lm_step(z, glob, red, lam, prior_prec, z_prior)
            X0_t = []
            for a, loc, X0 in zip(aux, local, X0c, strict=True):
                x, pred = _lm_back(a, loc, dz, X0, pred)
                X0_t.append(x)
            glob_t, local_t, rs_t, _ = self._linearize(z_t, X0_t, chunks, keep_r=True)
            ok, z, glob, lam, done, numbers = _lm_accept(z, glob, z_t, glob_t, dz, pred, lam,
                                                         done, rtol, prior_prec, z_prior)
            kept = [_lm_keep(ok, (xt, lt, rt), (x, lo, r))
                    for xt, lt, rt, x, lo, r in zip(X0_t, local_t, rs_t, X0c, local, rs, strict=True)]
            X0c, local, rs = [k[0] for k in kept], [k[1] for k in kept], [k[2] for k in kept]
            c, lam_max, all_done, rel = (float(v) for v in numbers)
            self.iterations += 1
            history.append(c)
            prog.update(it / max_iter, f"{label} iter {it:3d}  loss {c:.6e}  lambda "
                        f"{lam_max:.1e}", eta=False)
            if all_done:
                self.converged = True
                break
            if pause is not None and G == 1 and rel < pause:  # what a run to ``pause`` stops at
                self.converged, self.paused = True, (lam, it, rel)
                break
        self.z, self.X0c, self.residuals = z, tuple(X0c), tuple(rs)

    def _run_optax(self, sharp, max_iter, rtol, prog, label, history):
        # the optax methods see all windows at once (programs keyed by the padded window count)
        pr = jax.device_put(self.problem(sharp))
        G = self.z.shape[0]
        X0 = self.X0
        shapeX = X0.shape[1:]
        x = jax.device_put(np.concatenate([np.asarray(self.z), X0.reshape(G, -1)], axis=1))
        P = len(self.spec.names)
        c0 = float(jnp.sum(_cost_batched(self.z, jax.device_put(X0), pr, spec=self.spec)))
        scale = jnp.asarray(max(c0, 1e-300))
        state = _optax_method(self.method).init(x)
        prev = None
        self.converged = False
        for it in range(1, max_iter + 1):
            x, state, v = _optax_update(x, state, pr, scale, spec=self.spec, method=self.method)
            v = float(v) * float(scale)
            self.iterations += 1
            history.append(v)
            prog.update(it / max_iter, f"{label} iter {it:3d}  loss {v:.6e}", eta=False)
            if prev is not None and abs(prev - v) < rtol * max(abs(prev), 1e-300):
                self.converged = True
                break
            prev = v
        x = np.asarray(x)
        self.z = jax.device_put(x[:, :P])
        self.X0c = _split(x[:, P:].reshape((G,) + shapeX), self.chunk)


def _zeros_like_glob(G: int, P: int, dtype):
    return jax.device_put((np.zeros((G, P, P), dtype), np.zeros((G, P), dtype), np.zeros((G,), dtype)))


def _split(X0: np.ndarray, chunk: int) -> tuple:
    """(G, W, nx) start states as device arrays of ``chunk`` windows each."""
    X0 = np.asarray(X0)
    return tuple(jax.device_put(X0[:, i:i + chunk]) for i in range(0, X0.shape[1], chunk))


def _chunks(pr: _lm.Problem, chunk: int) -> list[_lm.Problem]:
    """The problem on the device as one ``_lm.Problem`` per chunk of ``chunk`` windows (the
    window fields sliced on the host: no program per slice)."""
    per_window = ("y", "tau", "weight", "pad")
    shared = jax.device_put({k: np.asarray(v) for k, v in pr._asdict().items() if k not in per_window})
    W = np.asarray(pr.y).shape[1]
    out = []
    for i in range(0, W, chunk):
        part = jax.device_put({k: np.asarray(getattr(pr, k))[:, i:i + chunk] for k in per_window})
        out.append(_lm.Problem(**shared, **part))
    return out
