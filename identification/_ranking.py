"""What the structure search ranks a candidate fit by, without building its whole result.

A structure-search candidate (``_structure``) needs of its fit only what its table row shows:
the residual over what the noise explains (the misfit test), the residual tests, the lag-1
autocorrelation of the residuals (the BIC's effective observations), the number of free
parameters and the targets' values (how far they move). `ranking` computes exactly these,
the way ``_estimates.build_results`` does (the same residuals at the solution, the same effort
noise draw, the same tests, the same extreme-value rule; the targets op by op, not compiled
for each structure), and none of the rest: no covariance,
no noise-model intervals, no sensitivities to the assumed values, no identifiability, no
per-wheel diagnosis. The residuals at the solution are the solver's own (its last accepted
iterate's), so that takes one residual evaluation of the log (the effort-noise response), where
the whole result takes about forty. The chosen candidate gets its whole result (``_fit.finish`` or a refined fit).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ._extremes import extreme_coordinates, extreme_quantities
from ._model import model_of, values_of
from ._noise_scores import effort_noise_residuals
from ._params import COMBINATIONS, FRICTION, PHYSICAL, fixed_quantities, normal_force, positive
from ._residuals import residual_tests
from ._verdict import misfit

TARGETS = (*PHYSICAL, *COMBINATIONS)  # the quantities whose moves the table shows


@dataclasses.dataclass(frozen=True)
class Ranking:
    """One candidate fit, as far as the structure table needs it.

    Attributes:
        parameters: free global parameters [1].
        residual_vs_expected: RMS residual over what the noise model explains [1]
            (``fit["residual_vs_expected"]``).
        misfit: whether the fit misfits (``FitResult.misfit``).
        tests_passed: whether its residual tests pass.
        rho1: lag-1 autocorrelation of the whitened residuals (``fit["residual_autocorrelation"]``).
        values: target -> its value (NaN where it ran to an extreme), as ``FitResult.params`` and
            ``combinations`` hold it.
        fixed: the targets held at known values.
    """

    parameters: int
    residual_vs_expected: float
    misfit: bool
    tests_passed: bool
    rho1: float
    values: dict[str, float]
    fixed: frozenset[str]


def _targets(z, refs, fixed, geo, spec):
    """The targets (log values: all are positive) as a function of the fit coordinates ``z``."""
    v = values_of(z, refs, fixed, spec)
    p, _, _ = model_of(v, geo)
    q = {"A": p.A, "B": p.B, "C": p.C, "2A+C": 2 * p.A + p.C, "4B+C": 4 * p.B + p.C}
    for t in FRICTION:
        f = jnp.atleast_1d(getattr(p, t.field))
        q[t.field] = jnp.mean(f)
        q[t.key] = t.torque(jnp.mean(f), normal_force(p.A, geo[0], geo[1], geo[4]))
    return jnp.stack([jnp.log(q[n]) if positive(n) else q[n] for n in TARGETS])


def _targets_and_jacobian(z, refs, fixed, geo, spec):
    """The targets and, where the extreme-value rule reads it, their Jacobian (zeros elsewhere:
    with no coordinate at an extreme and finite values the rule reads only its finiteness).
    Evaluated op by op: no program to compile for each candidate's structure."""
    f = lambda zz: _targets(zz, refs, fixed, geo, spec)  # noqa: E731
    qv = np.asarray(f(z))
    if extreme_coordinates(z, list(spec.names), spec.is_log) or not np.all(np.isfinite(qv)):
        return qv, np.asarray(jax.jacfwd(f)(z))
    return qv, np.zeros((len(TARGETS), len(spec.names)))


def ranking(run, gi: int = 0) -> Ranking:
    """The `Ranking` of group ``gi`` of a solved fit (an ``_estimates.Run``)."""
    with np.errstate(all="ignore"):
        return _ranking(run, gi)


def _ranking(run, gi: int) -> Ranking:
    solver = run.solver
    pr = solver.problem(run.sharpness)
    if solver.residuals is not None:  # what the run evaluated at its iterate
        r_all = np.concatenate([np.asarray(r) for r in solver.residuals], axis=1)
    else:
        r_all = np.asarray(solver.linearize(pr)[0])
    r_all = np.nan_to_num(r_all, nan=0.0, posinf=0.0, neginf=0.0)
    noise_r = effort_noise_residuals(solver, pr, run.groups, run.windows)
    gr, win = run.groups[gi], run.windows[gi]
    W = win.y.shape[0]
    r = r_all[gi, :W]
    r3 = r.reshape(W, -1, 4)
    den = np.sum(r3**2)
    rho1 = float(np.sum(r3[:, 1:] * r3[:, :-1]) / den) if den > 0 else 0.0
    res = r3 / win.weight[:, :, None]
    y = win.y
    rms = float(np.sqrt(np.mean(res**2)))
    noise = float(np.sqrt(np.mean([d.sigma_raw**2 for d in gr])))
    proc = 0.0
    noise_res = None
    if noise_r is not None:
        noise_res = (noise_r[gi, :W] - r_all[gi, :W]).reshape(W, -1, 4) / win.weight[:, :, None]
        proc = float(np.sqrt(np.mean(noise_res**2)))
    expected = math.sqrt(noise**2 + proc**2)
    ratio = rms / expected if expected > 0 else math.inf
    tests = residual_tests(res, y, win.tau, gr[0].dt, noise, noise_res, run.sharpness)
    spec = solver.spec
    refs, fixed, geo, z = (np.asarray(a)[gi] for a in (pr.refs, pr.fixed, pr.geo, solver.z))
    qv, Jq = _targets_and_jacobian(z, refs, fixed, geo, spec)
    held = fixed_quantities(spec.fixed) & set(TARGETS)  # the targets held at known values
    ext = extreme_quantities(list(TARGETS), qv, Jq, z, list(spec.names), spec.is_log, positive)
    values = {}
    for i, n in enumerate(TARGETS):
        val = float(np.exp(qv[i])) if positive(n) else float(qv[i])
        values[n] = math.nan if n in ext and n not in held else val
    return Ranking(len(spec.names), ratio, misfit(ratio, rms, float(np.sqrt(np.mean(y**2)))),
                   bool(tests.passed), rho1, values, frozenset(held))
