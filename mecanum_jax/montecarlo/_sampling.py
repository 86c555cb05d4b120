"""Per-robot parameter draws for Monte Carlo studies.

* Distributions: [`Normal`][mecanum_jax.montecarlo.Normal], [`Uniform`][mecanum_jax.montecarlo.Uniform],
  [`LogNormal`][mecanum_jax.montecarlo.LogNormal] (``LogNormal.spread(nominal, 0.1)``: mean ``nominal``, relative
  standard deviation 10%, always positive), per field of [`ModelParams`][mecanum_jax.ModelParams]
  ([`ParamSampler`][mecanum_jax.montecarlo.ParamSampler], [`parse_spread`][mecanum_jax.montecarlo.parse_spread]), or
  jointly from an identification fit and its covariance ([`FitSampler`][mecanum_jax.montecarlo.FitSampler], read from
  the ``identify`` JSON by ``mecanum_jax.internal.read_result_file``).
* Robot i's draws use ``fold_in(key, i)`` ([`sample_params`][mecanum_jax.montecarlo.sample_params],
  [`robot_keys`][mecanum_jax.montecarlo.robot_keys]): they do not depend on the chunk size or the number of devices.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mecanum_jax import ModelParams, OptionError, normal_force
from mecanum_jax.internal import FRICTION_TERMS, read_result_file

FIELDS = tuple(f.name for f in dataclasses.fields(ModelParams))  # what a sampler may draw
NON_NEGATIVE = ("f", "b")  # fields that may be 0 (friction); the rest must be > 0
TORQUES = {t.key: t.field for t in FRICTION_TERMS}  # a fit's friction torque -> its field, torque / N (3.47)


@dataclasses.dataclass(frozen=True)
class Normal:
    """Normal distribution ``N(mean, std^2)`` of one parameter.

    Attributes:
        mean: the mean, in the parameter's unit.
        std: the standard deviation, in the parameter's unit.
    """

    mean: float
    std: float

    def sample(self, key, dtype):
        return self.mean + self.std * jax.random.normal(key, (), dtype)


@dataclasses.dataclass(frozen=True)
class Uniform:
    """Uniform distribution on ``[low, high)`` of one parameter.

    Attributes:
        low: lower bound, in the parameter's unit.
        high: upper bound, in the parameter's unit.
    """

    low: float
    high: float

    def sample(self, key, dtype):
        return jax.random.uniform(key, (), dtype, self.low, self.high)


@dataclasses.dataclass(frozen=True)
class LogNormal:
    """Log-normal distribution ``exp(N(mu, sigma^2))`` of one parameter (always positive).

    [`spread`][mecanum_jax.montecarlo.LogNormal.spread] parametrises it by mean and relative standard deviation.

    Attributes:
        mu: mean of the logarithm (log of the parameter's unit).
        sigma: standard deviation of the logarithm [1].
    """

    mu: float
    sigma: float

    @classmethod
    def spread(cls, mean: float, rel_std: float) -> LogNormal:
        """Mean ``mean`` and standard deviation ``rel_std * mean`` (``rel_std`` = 0.1 for 10%)."""
        if not (mean > 0 and rel_std >= 0 and math.isfinite(mean) and math.isfinite(rel_std)):
            raise OptionError("log-normal spread", (mean, rel_std), "needs a finite mean > 0 and rel_std >= 0")
        s2 = math.log1p(rel_std**2)
        return cls(math.log(mean) - 0.5 * s2, math.sqrt(s2))

    def sample(self, key, dtype):
        return jnp.exp(self.mu + self.sigma * jax.random.normal(key, (), dtype))


@dataclasses.dataclass(frozen=True)
class ParamSampler:
    """Independent per-field draws around a nominal [`ModelParams`][mecanum_jax.ModelParams].

    Attributes:
        nominal: the nominal parameters (fields not in ``dists`` stay at their value).
        dists: ``{field: distribution}`` with fields of ModelParams (A, B, C, f, R, r, sx, sy, g, b).
    """

    nominal: ModelParams
    dists: tuple  # ((name, dist), ...), hashable

    def __init__(self, nominal: ModelParams, dists: dict | Sequence):
        items = tuple(sorted(dict(dists).items()))
        for name, _ in items:
            if name not in FIELDS:
                raise OptionError("sampler", name, f"cannot sample parameter {name!r}; choose from {', '.join(FIELDS)}")
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "dists", items)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.dists)

    sampled_fields = names

    def draw(self, key, dtype) -> dict:
        """One robot's sampled fields ``{name: scalar}`` (pure; vmapped over robots)."""
        keys = jax.random.split(key, max(len(self.dists), 1))
        return {n: d.sample(k, dtype) for (n, d), k in zip(self.dists, keys, strict=False)}

    def describe(self) -> dict:
        return {n: dataclasses.asdict(d) | {"kind": type(d).__name__} for n, d in self.dists}


def parse_spread(text: str, nominal: ModelParams) -> ParamSampler:
    """Parse ``"A=5%,B=10%,f=0.3"`` into log-normal spreads (relative standard deviations).

    Args:
        text: ``NAME=SPREAD,...`` with fields of ModelParams; a spread is a percentage
            (``5%``) or a fraction (``0.05``) of the nominal value.
        nominal: the nominal parameters, the means of the draws.

    Returns:
        A [`ParamSampler`][mecanum_jax.montecarlo.ParamSampler] drawing every named field log-normally, the others
        fixed.

    Raises:
        OptionError: a malformed item, an unknown parameter or a negative spread.
    """
    dists = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, eq, val = item.partition("=")
        name, val = name.strip(), val.strip()
        bad = functools.partial(OptionError, "--spread", item)
        if not eq or not name or not val:
            raise bad("expected NAME=PERCENT%, e.g. A=5%")
        if name not in FIELDS:
            raise bad(f"unknown parameter {name!r} (choose from {', '.join(FIELDS)})")
        try:
            rel = float(val[:-1]) / 100.0 if val.endswith("%") else float(val)
        except ValueError:
            raise bad(f"{val!r} is not a number") from None
        if not (rel >= 0 and math.isfinite(rel)):
            raise bad("the spread must be finite and >= 0")
        if not val.endswith("%") and rel > 1:
            raise bad(f"write a percentage ({val}%) or a fraction <= 1 ({rel / 100:g})")
        mean = float(np.mean(np.asarray(getattr(nominal, name))))
        dists[name] = LogNormal.spread(mean, rel)
    return ParamSampler(nominal, dists)


def _canon(name: str) -> str:
    n = name.replace(" ", "").replace("_", "").replace("*", "")
    return next((t for t in TORQUES if t.lower() == n.lower()), n)


@dataclasses.dataclass(frozen=True)
class FitSampler:
    """Joint normal draws from an identification fit ``mean`` and ``covariance``.

    ``names`` are fields of ModelParams or ``"Nf"`` (the friction torque N f; f then follows
    from the drawn A through N = m_pc g / 4, (3.47)). Parameters of the fit that were not
    identified stay at their fitted value; the fit's nuisance quantities (torque constant,
    effort biases, ...) are dropped, leaving the marginal distribution of the rest; the fit's
    ``geometry`` (R, r, sx, sy), when present, replaces the nominal one. Draws with a
    non-positive value are flagged ``INVALID`` by [`run_study`][mecanum_jax.montecarlo.run_study].

    Attributes:
        nominal: the parameters not drawn (and the geometry, unless the fit has one).
        names: the drawn quantities, fields of ModelParams or ``"Nf"``.
        mean: their fitted values, in their units ([kg m^2] for A, B, C, [N m] for Nf).
        chol: a square root of their covariance, rows as tuples.
    """

    nominal: ModelParams
    names: tuple
    mean: tuple
    chol: tuple  # a square root of the covariance, rows as tuples (hashable)

    @classmethod
    def from_json(cls, path: str, nominal: ModelParams | None = None) -> FitSampler:
        """Read an ``identify`` / ``calibrate`` result (``mecanum_jax.internal.read_result_file``).

        Raises:
            OptionError: the file is not such a fit (the message names what is missing).
        """
        fit = read_result_file(path, "--from-fit")
        if not isinstance(fit.raw.get("params"), dict):
            raise OptionError("--from-fit", path, "is not an identify result (no 'params' object)")
        values = {_canon(k): v for k, v in fit.values.items()}
        identified = {_canon(k): v for k, v in fit.identified.items()}
        nominal = (nominal or ModelParams.paper()).replace(
            **{k: v for k, v in values.items() if k in FIELDS})
        g = {k: v for k, v in fit.geometry.items() if k in FIELDS}
        nominal = nominal.replace(**g) if g else nominal
        names = [_canon(n) for n in fit.covariance_names]
        # Nuisance quantities of the fit (torque constant, biases, per-wheel arms) are not
        # parameters of the model: drop them, which leaves the marginal normal of the rest.
        keep = [i for i, n in enumerate(names) if (n in FIELDS or n in TORQUES) and identified.get(n, True)]
        matrix = fit.covariance[np.ix_(keep, keep)]
        names = [names[i] for i in keep]
        for n in names:
            if n not in values:
                raise OptionError("--from-fit", path, f"parameter {n!r} has no 'value'")
        if not names:
            raise OptionError("--from-fit", path, "has no identified parameters with a covariance")
        w, v = np.linalg.eigh(0.5 * (matrix + matrix.T))  # robust square root of a PSD matrix
        if not np.all(np.isfinite(w)) or np.any(w < -1e-9 * max(np.max(np.abs(w)), 1e-300)):
            raise OptionError("--from-fit", path, "the covariance matrix is not positive semi-definite")
        root = v * np.sqrt(np.clip(w, 0.0, None))
        return cls(nominal, tuple(names), tuple(values[n] for n in names), tuple(map(tuple, root)))

    def draw(self, key, dtype) -> dict:
        z = jax.random.normal(key, (len(self.names),), dtype)
        x = jnp.asarray(self.mean, dtype) + jnp.asarray(self.chol, dtype) @ z
        out = {n: x[i] for i, n in enumerate(self.names) if n not in TORQUES}
        drawn = [t for t in TORQUES if t in self.names]
        if drawn:
            p = self.nominal.replace(**out)
            for t in drawn:
                out[TORQUES[t]] = x[self.names.index(t)] / normal_force(p)  # (3.47)
        return out

    @property
    def sampled_fields(self) -> tuple[str, ...]:
        return tuple(sorted({TORQUES.get(n, n) for n in self.names}))

    def describe(self) -> dict:
        return {"kind": "fit", "names": list(self.names), "mean": list(self.mean),
                "chol": [list(r) for r in self.chol]}


def sampled_fields(sampler) -> tuple[str, ...]:
    """The ModelParams fields a sampler draws."""
    return getattr(sampler, "sampled_fields", None) or tuple(sampler.names)


def sample_params(sampler, key, robots, dtype=jnp.float32) -> dict:
    """Draws of robots ``robots`` (indices): ``{field: (len(robots),) array}``.

    Robot i always gets ``sampler.draw(fold_in(key, i))``, whatever else is drawn with it.

    Args:
        sampler: a [`ParamSampler`][mecanum_jax.montecarlo.ParamSampler],
            [`FitSampler`][mecanum_jax.montecarlo.FitSampler] or any object with a pure
            ``draw(key, dtype) -> {field: scalar}``.
        key: the study's ``jax.random`` key.
        robots: the robot indices, (n,) integers.
        dtype: float dtype of the draws.

    Returns:
        ``{field: (n,) array}`` in the fields' units.
    """
    idx = jnp.asarray(robots, jnp.uint32)
    return _draw_jit(sampler, key, idx, jnp.dtype(dtype))


def _draw(sampler, key, idx, dtype):
    k = jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i), 2)[0])(idx)
    return jax.vmap(lambda ki: sampler.draw(ki, dtype))(k)


_draw_jit = jax.jit(_draw, static_argnums=(0, 3))


def robot_keys(key, robots):
    """The per-robot keys handed to user ``controller`` / ``initial_state`` functions.

    Args:
        key: the study's ``jax.random`` key.
        robots: the robot indices, (n,) integers.

    Returns:
        (n,) keys, robot i's being ``fold_in`` of ``key`` with i (different from its draws' key).
    """
    idx = jnp.asarray(robots, jnp.uint32)
    return jax.vmap(lambda i: jax.random.split(jax.random.fold_in(key, i), 2)[1])(idx)
