"""The refinement stage: the groups' windows stacked into one problem, and the optimiser on it.

``stack`` pads every group to the same number of windows and builds the ``_lm.Problem`` arrays;
:class:`Solver` holds the iterate (fit coordinates ``z`` and window start states ``X0`` of every
group) and runs Levenberg-Marquardt (``_lm``) or an optax method on it. The jitted updates live
at module level keyed on the static :class:`~identification._model.Spec` (and the method), so
they compile once per fit structure: a second fit with the same structure and shapes, or the
next continuation stage (the sharpness is a traced leaf), reuses the compiled code.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax.internal import Progress, cached_jit

from . import _lm
from ._data import Windows
from ._model import Spec
from ._params import positive
from ._setup import Setup

LAMBDA0 = 1e-3
TRACES = {"ne": 0, "optax": 0}  # trace counts of the jitted updates (tests; chex-style)


def stack(win: list[Windows], setups: list[Setup], names, model: str, g: float):
    """Stack the groups' windows (padded to equal counts) into the fields of one ``_lm.Problem``
    (lists over groups) and the start states ``X0`` of every group."""
    Wmax = max(w.y.shape[0] for w in win)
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
        if model == "rolling":
            X0 = np.stack([X0.sum(1), -X0[:, 0] + X0[:, 1] + X0[:, 2] - X0[:, 3],
                           -X0[:, 0] + X0[:, 1] - X0[:, 2] + X0[:, 3]], axis=1)
        X0s.append(X0)
    return fields, X0s


def _ne_one(z, X0, pr, spec):
    r, J = _lm.linearize(z, X0, pr, spec)
    return _lm.normal_equations(z, r, J, pr, len(spec.names)), r, J


def _solve_one(ne, lam):
    dz, dX = _lm.schur_solve(ne, lam)
    return dz, dX, _lm.predicted_decrease(ne, dz, dX)


def _select(ok, a, b):
    """a where ok (per group, leading axis) else b."""
    return jnp.where(ok.reshape((-1,) + (1,) * (a.ndim - 1)), a, b)


# One Levenberg-Marquardt iteration of every group (G leading) is three programs: the damped
# steps and trial points, their linearisation (_ne_batched: accepted steps, the usual case, need
# no second pass), and acceptance. The Jacobian stays a program of its own, compiled once.
@cached_jit
def _lm_trial(z, X0, ne, lam):
    """Damped steps (Schur complement) and the trial points."""
    dz, dX, pred = jax.vmap(_solve_one)(ne, lam)
    return z + dz, X0 + dX, dz, pred


@cached_jit
def _lm_accept(z, X0, ne, z_t, X0_t, ne_t, dz, pred, lam, done, rtol):
    """Acceptance, Nielsen's damping update on success and fourfold on failure, convergence;
    groups already ``done`` keep their iterate and damping. Also the progress numbers."""
    c_old, c_new = ne.cost, ne_t.cost
    ok = jnp.isfinite(c_new) & (c_new < c_old) & ~done
    rel = (c_old - c_new) / jnp.maximum(c_old, 1e-300)
    rho = (c_old - c_new) / jnp.maximum(pred, 1e-300)
    z = _select(ok, z_t, z)
    X0 = _select(ok, X0_t, X0)
    ne = jax.tree.map(functools.partial(_select, ok), ne_t, ne)
    shrink = jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * jnp.clip(rho, 0, 1) - 1.0) ** 3)
    lam = jnp.where(ok, jnp.maximum(lam * shrink, 1e-12), jnp.where(done, lam, lam * 4.0))
    step_small = jnp.max(jnp.abs(dz), axis=1) < 1e-12
    done = done | (ok & (rel < rtol)) | (lam > 1e10) | (~ok & step_small)
    return z, X0, ne, lam, done, (jnp.sum(ne.cost), jnp.max(lam), jnp.all(done))


# traces kept on disk when the command-line program turns its cache on (_trace_cache.py): the
# Jacobian's vmap-of-jvp through the integrator takes longer to trace than a fit takes to run
@functools.partial(cached_jit, static_argnames=("spec",))
def _ne_batched(z, X0, pr, spec):
    TRACES["ne"] += 1
    return jax.vmap(functools.partial(_ne_one, spec=spec))(z, X0, pr)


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
        z: (G, P) fit coordinates. X0: (G, W, nx) window start states.
        iterations: iterations run so far. converged: whether the last stage converged.
    """

    fields: dict[str, list]
    spec: Spec
    method: str
    dt: float
    z: jax.Array
    X0: jax.Array
    iterations: int = 0
    converged: bool = False

    @classmethod
    def create(cls, fields, X0s, spec: Spec, method: str, dt: float) -> Solver:
        # device_put, not jnp.asarray: a transfer, not one small compiled program per array
        return cls(fields, spec, method, float(dt), jax.device_put(np.stack(fields["z_prior"])),
                   jax.device_put(np.stack(X0s)))

    def problem(self, sharp: float, tau=None) -> _lm.Problem:
        """The stacked problem at friction sharpness ``sharp`` (optionally another effort)."""
        G = len(self.fields["y"])
        pr = {k: np.stack(v) for k, v in self.fields.items()}
        if tau is not None:
            pr["tau"] = tau
        pr = jax.device_put(pr)
        dtype = pr["y"].dtype
        return _lm.Problem(dt=jax.device_put(np.full((G,), self.dt, dtype)),
                           sharp=jax.device_put(np.full((G,), sharp, dtype)), **pr)

    def linearize(self, pr: _lm.Problem):
        """Residuals (G, W, n) and Jacobian (G, W, n, P + nx) at the current iterate."""
        _, r, J = _ne_batched(self.z, self.X0, pr, spec=self.spec)
        return r, J

    def lock(self, sharp: float) -> np.ndarray:
        """Lock the directions the log does not determine at the start; returns (G,) counts."""
        pr = self.problem(sharp)
        ne = jax.tree.map(np.asarray, _ne_batched(self.z, self.X0, pr, spec=self.spec)[0])
        P = len(self.spec.names)
        precs, counts = [], []
        prior_prec = np.asarray(pr.prior_prec)
        for gi in range(self.z.shape[0]):
            Hll, Hgl = ne.Hll[gi], ne.Hgl[gi]
            info = (ne.Hgg[gi] - prior_prec[gi]
                    - np.einsum("wpx,wxq->pq", Hgl, np.linalg.solve(Hll, np.swapaxes(Hgl, 1, 2))))
            prec, weak, _ = _lm.lock_precision(info, P, _lm.LOCK_REL_STD, _lm.LOCK_STD)
            precs.append(prec)
            counts.append(int(np.sum(np.asarray(weak))))
        self.fields["prior_prec"] = precs
        return np.array(counts)

    def with_substeps(self, n_sub: int) -> Solver:
        """The same iterate with another RK4 substep count (another compiled structure)."""
        return dataclasses.replace(self, spec=dataclasses.replace(self.spec, n_sub=n_sub))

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
            history: list[float]) -> None:
        """Iterate at sharpness ``sharp`` until converged or ``max_iter``."""
        if self.method == "lm":
            self._run_lm(sharp, max_iter, rtol, prog, label, history)
        else:
            self._run_optax(sharp, max_iter, rtol, prog, label, history)

    def _run_lm(self, sharp, max_iter, rtol, prog, label, history):
        pr = self.problem(sharp)
        G = self.z.shape[0]
        z, X0 = self.z, self.X0
        lam = jax.device_put(np.full((G,), LAMBDA0, z.dtype))  # not weakly typed: one trace
        done = jax.device_put(np.zeros((G,), bool))
        ne = _ne_batched(z, X0, pr, spec=self.spec)[0]
        rtol = jax.device_put(np.asarray(rtol, z.dtype))
        self.converged = False
        for it in range(1, max_iter + 1):
            z_t, X0_t, dz, pred = _lm_trial(z, X0, ne, lam)
            ne_t = _ne_batched(z_t, X0_t, pr, spec=self.spec)[0]
            z, X0, ne, lam, done, numbers = _lm_accept(z, X0, ne, z_t, X0_t, ne_t, dz, pred, lam,
                                                       done, rtol)
            c, lam_max, all_done = (float(v) for v in numbers)
            self.iterations += 1
            history.append(c)
            prog.update(it / max_iter, f"{label} iter {it:3d}  loss {c:.6e}  lambda "
                        f"{lam_max:.1e}", eta=False)
            if all_done:
                self.converged = True
                break
        self.z, self.X0 = z, X0

    def _run_optax(self, sharp, max_iter, rtol, prog, label, history):
        pr = self.problem(sharp)
        G = self.z.shape[0]
        shapeX = self.X0.shape[1:]
        x = jnp.concatenate([self.z, self.X0.reshape(G, -1)], axis=1)
        P = len(self.spec.names)
        c0 = float(jnp.sum(_cost_batched(self.z, self.X0, pr, spec=self.spec)))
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
        self.z = x[:, :P]
        self.X0 = x[:, P:].reshape((G,) + shapeX)
