"""The batch layout of [`rollout`][mecanum_jax.montecarlo.rollout]: robot axes, padding, sharding and cache tiles.

Per-robot leaves have the robot index leading in the caller's convention and trailing (the
*minor* axis) inside the rollout; shared leaves broadcast. The batch is padded (the last robot
repeated) to a whole number of tiles, each a multiple of the device count and, when tiled, of
`TILE_ALIGN` robots per device; the time loop runs tile by tile (``lax.map``) so a tile's
state and stage temporaries stay in cache.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.sharding import PartitionSpec as P

AXIS = "robots"  # name of the mesh axis the batch is split over
DEFAULT_CPU_TILE = 8192  # float32 robots per device per cache block (half in float64; benchmarks/RESULTS.md)
TILE_ALIGN = 64  # robots per device in a tile are a multiple of this (odd sizes cost up to 2.5x)


def cdiv(a: int, b: int) -> int:
    """Ceiling of ``a / b`` for positive integers."""
    return -(-a // b)


def robot_axes(tree, n: int, trailing: bool = False):
    """Per leaf: 0 if its leading dimension is n (per robot), else -1 (shared). With
    ``trailing``, the robot axis is the last one instead, and per-robot leaves get 1."""

    def ax(x):
        shape = getattr(x, "shape", ())
        if trailing:
            return 1 if len(shape) >= 1 and shape[-1] == n else -1
        return 0 if len(shape) >= 1 and shape[0] == n else -1

    return jax.tree.map(ax, tree)


def to_soa(x, batched: bool):
    """Per-robot leaf (n, ...) -> (..., n); shared leaf (...) -> (..., 1) (broadcasts)."""
    x = jnp.asarray(x)
    if batched:
        return jnp.moveaxis(x, 0, -1)
    return x if x.ndim == 0 else x[..., None]


def pad(x, n_pad: int, axis: int = 0):
    """Repeat the last robot n_pad times along the robot axis (0 leading, 1 trailing)."""
    if n_pad == 0:
        return x
    ax = 0 if axis == 0 else x.ndim - 1
    last = lax.slice_in_dim(x, x.shape[ax] - 1, x.shape[ax], axis=ax)
    return jnp.concatenate([x, jnp.repeat(last, n_pad, axis=ax)], axis=ax)


def spec(x, axis: int):
    """PartitionSpec splitting the robot axis of a leaf over the mesh."""
    return P(AXIS) if axis == 0 else P(*([None] * (jnp.ndim(x) - 1)), AXIS)


def put(x, sharding):
    """A global array from the same values on every process (also with several hosts, where
    each process supplies only the shards its own devices hold)."""
    x = np.asarray(x)
    return jax.make_array_from_callback(x.shape, sharding, lambda idx: x[idx])


def plan(n: int, n_devices: int, tile, dtype, platform: str) -> tuple[int, int]:
    """``(n_tiles, robots per tile)`` for n robots (``tile`` as in [`Execution`][mecanum_jax.montecarlo.Execution])."""
    if tile == "auto":  # the same bytes per cache block in either precision
        tile = DEFAULT_CPU_TILE * 4 // jnp.dtype(dtype).itemsize if platform == "cpu" else None
    n_tiles = 1 if not tile or n <= tile * n_devices else cdiv(n, int(tile) * n_devices)
    align = n_devices * (TILE_ALIGN if n_tiles > 1 else 1)
    return n_tiles, cdiv(cdiv(n, n_tiles), align) * align


def split(x, code: int, n_tiles: int):
    """Per-robot leaf -> (n_tiles, ..., per) (code 1: robot axis last) or (n_tiles, per, ...)
    (code 0: robot axis first); robot b goes to tile b % n_tiles at position b // n_tiles (a
    reshape of the robot axis, which keeps each device's contiguous block on that device)."""
    if code == 1:
        return jnp.moveaxis(x.reshape(x.shape[:-1] + (-1, n_tiles)), -1, 0)
    return jnp.moveaxis(x.reshape((-1, n_tiles) + x.shape[1:]), 1, 0)


def merge(x):
    """Inverse of `split` for outputs with the robot axis last: (n_tiles, ..., per) -> (..., n)."""
    x = jnp.moveaxis(x, 0, -1)
    return x.reshape(x.shape[:-2] + (-1,))


def tile_map(fn, trees, codes, n_tiles):
    """``lax.map`` of ``fn`` over tiles of the per-robot leaves of ``trees`` (leaves whose code
    is negative are shared and closed over); returns (y_end, peak, sums) merged back and the
    per-tile paths as they are."""
    leaves, treedef = jax.tree.flatten(trees)
    cl = jax.tree.leaves(codes)
    mapped = [i for i, c in enumerate(cl) if c >= 0]

    def one(xs):
        full = list(leaves)
        for i, x in zip(mapped, xs, strict=True):
            full[i] = x
        return fn(*jax.tree.unflatten(treedef, full))

    y_end, peak, sums, paths, t_paths = lax.map(one, [split(leaves[i], cl[i], n_tiles) for i in mapped])
    return jax.tree.map(merge, y_end), merge(peak), tuple(merge(a) for a in sums), paths, t_paths
