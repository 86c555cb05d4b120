"""Split a pytree into its array leaves (traced by ``jax.jit``) and the rest (static).

A torque input of ``simulate`` or a rollout may be a callable pytree with array leaves: the
arrays are traced arguments of the jitted loop, and the callables and other leaves are a
hashable static key, so a new array does not compile anew.
"""

from __future__ import annotations

import jax
import numpy as np


def _is_array(x) -> bool:
    return isinstance(x, (jax.Array, np.ndarray, np.generic, float, int)) and not isinstance(x, bool)


def node_types(treedef):
    """The node types of a treedef, nested: PyTreeDefs of two register_dataclass classes with
    the same fields compare equal in jax 0.10, so the static key of jit must name the types.

    Args:
        treedef: a ``jax.tree_util.PyTreeDef``.

    Returns:
        ``None`` for a leaf, else ``(node type, (children's node types, ...))``.
    """
    data = treedef.node_data()
    if data is None:
        return None
    return (data[0], tuple(node_types(c) for c in treedef.children()))


def partition(tree):
    """``(dyn, static)``: the array leaves of ``tree`` (``None`` elsewhere) and a hashable key
    of the rest (treedef, the non-array leaves, the node types); `combine` inverts it."""
    leaves, treedef = jax.tree.flatten(tree)
    dyn = [x if _is_array(x) else None for x in leaves]
    static = tuple(None if _is_array(x) else x for x in leaves)
    return dyn, (treedef, static, node_types(treedef))


def combine(dyn, static):
    """The tree that `partition` split into ``dyn`` and ``static``."""
    treedef, st = static[:2]
    return jax.tree.unflatten(treedef, [d if s is None else s for d, s in zip(dyn, st, strict=True)])
