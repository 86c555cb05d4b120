"""Settings of rollouts and studies, grouped in frozen dataclasses and passed on as objects
(as diffrax passes ``SaveAt`` and its step-size controllers), and the one helper that maps the
keywords of the previous release onto them with a ``DeprecationWarning``."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

AUTO = "auto"


@dataclasses.dataclass(frozen=True)
class SavePaths:
    """Which poses are saved: robots ``0 .. n-1`` every ``every`` steps.

    Attributes:
        n: number of robots whose poses are saved (0: none).
        every: steps between saved poses; ``None``: ``rollout`` saves about 100 poses per
            robot, ``run_study`` about 200 (the largest divisor of the step count at or below
            ``n_steps // 100`` or ``// 200``).
    """

    n: int = 0
    every: int | None = None


@dataclasses.dataclass(frozen=True)
class Execution:
    """How a rollout runs; none of it changes a robot's arithmetic beyond round-off.

    Attributes:
        shard: split the robots over all JAX devices (``None``: when there is more than one).
        tile: robots per device in one cache block, so the state and the stage temporaries
            stay in cache (2-2.5x at 100k-1M robots on a CPU). ``"auto"``: 8,192 robots per
            device in float32 and 4,096 in float64 on CPU devices, no tiling on accelerators
            (which want the whole batch at once); ``None``: no tiling.
        fast_trig: rotate with the vectorisable ``montecarlo.sincos`` polynomial (1 ulp of
            libm) instead of ``jnp.sin``/``jnp.cos``, which XLA:CPU does not vectorise.
    """

    shard: bool | None = None
    tile: int | str | None = AUTO
    fast_trig: bool = True


@dataclasses.dataclass(frozen=True)
class Plant:
    """The simulated robots of a study.

    Attributes:
        model: 'paper' (3.29) or 'rolling' (a name in ``mecanum_jax.MODELS``: the study records it).
        smoothing: the friction sgn approximation, as in [`mecanum_jax.simulate`][mecanum_jax.simulate].
        integrator: 'rk4', 'heun' or 'euler', as in [`mecanum_jax.simulate`][mecanum_jax.simulate].
        max_wheel_rate: a robot whose ``|dphi|`` exceeds this [rad/s] is ``DIVERGED``.
    """

    model: str = "paper"
    smoothing: Any = "paper"
    integrator: str = "rk4"
    max_wheel_rate: float = 1e4


def deprecated(fn: str, old: dict, moves: dict[str, str]) -> dict:
    """The old keywords of ``fn`` that were given, with one ``DeprecationWarning`` naming their
    new homes (``moves[name]``); an unknown keyword is a ``TypeError`` as Python gives it."""
    unknown = sorted(set(old) - set(moves))
    if unknown:
        raise TypeError(f"{fn}() got an unexpected keyword argument {unknown[0]!r}")
    if old:
        names = ", ".join(f"{n}=..." for n in old)
        warnings.warn(f"{fn}({names}) is deprecated and will be removed in the next release; use "
                      + ", ".join(moves[n] for n in old), DeprecationWarning, stacklevel=4)
    return old
