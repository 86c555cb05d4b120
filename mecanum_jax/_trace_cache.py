"""Traced programs kept on disk, so that a second process does not trace them again.

JAX's persistent compilation cache (``cli/_cache.py``) keeps compiled XLA programs, but every
new process still traces and lowers each jitted function before it can look the program up. For
the identification's Jacobian (``vmap`` over windows of ``vmap`` over directions of ``jvp``
through the integrator's ``scan``) tracing alone takes about 3 s, more than the fit itself.
`cached_jit` is ``jax.jit`` that also serialises the traced program with ``jax.export``
(StableHLO, JAX's stable format for traced programs) into the folder `set_directory`
names; the next process with the same code, versions, options and argument shapes loads it
(milliseconds) and calls it, and the compilation cache then supplies the compiled program.

The cache is off unless `set_directory` names a folder (the command-line program does,
beside the compilation cache); the library itself never writes anywhere. A key covers everything
a trace depends on: the function, the hash of every source file of ``mecanum_jax`` and of the
function's own package, the JAX and jaxlib versions, ``jax_enable_x64``, the default matmul
precision and dtype promotion, the backend, the static arguments' ``repr`` and the arguments'
tree, shapes, dtypes and weak types. Called under a transformation (tracers among the
arguments), or when the cache is off, a `cached_jit` function is plain ``jax.jit``. An
entry that cannot be read is traced again and rewritten; a trace that cannot be exported or
written leaves the function to plain ``jax.jit`` for the rest of the process. Several processes
may share the folder: entries are written atomically (``_io.write_bytes``).
``f.stored(*shapes)`` of a `cached_jit` function says whether a call with arguments of
those shapes would find its trace (``identification``'s shape buckets use it to prefer chunk
sizes an earlier process compiled).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import os
import pathlib
from collections.abc import Callable, Sequence

import jax
import numpy as np

from ._io import write_bytes

MAX_BYTES = 512 << 20  # least recently used entries beyond this are deleted
SUFFIX = ".jaxexport"

_directory: pathlib.Path | None = None
_source_hashes: dict[str, str] = {}


def set_directory(path: str | os.PathLike | None) -> None:
    """Keep traced programs in ``path`` (created if missing); ``None`` turns the cache off."""
    global _directory
    if path is None:
        _directory = None
        return
    p = pathlib.Path(path)
    p.mkdir(parents=True, exist_ok=True)
    _directory = p


def _source_hash(package: str) -> str:
    """sha256 of the names and contents of every ``.py`` file of ``package`` (memoised)."""
    h = _source_hashes.get(package)
    if h is None:
        root = pathlib.Path(importlib.import_module(package).__file__).parent
        d = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            d.update(str(f.relative_to(root)).encode())
            d.update(f.read_bytes())
        h = _source_hashes[package] = d.hexdigest()
    return h


def _aval(x) -> tuple:
    if isinstance(x, jax.ShapeDtypeStruct):
        return tuple(x.shape), str(np.dtype(x.dtype)), bool(x.weak_type)
    a = jax.typeof(x) if isinstance(x, jax.Array) else jax.typeof(jax.numpy.asarray(x))
    return a.shape, str(a.dtype), bool(getattr(a, "weak_type", False))


def _evict(folder: pathlib.Path, keep: pathlib.Path) -> None:
    entries = []
    for f in folder.glob(f"*{SUFFIX}"):
        try:
            st = f.stat()
        except OSError:
            continue
        entries.append((st.st_atime, st.st_size, f))
    total = sum(s for _, s, _ in entries)
    for _, size, f in sorted(entries, key=lambda e: e[0]):
        if total <= MAX_BYTES:
            break
        if f != keep:
            try:
                f.unlink()
                total -= size
            except OSError:
                pass


def cached_jit(fun: Callable, *, static_argnames: Sequence[str] = ()) -> Callable:
    """``jax.jit(fun, static_argnames=...)`` whose traces persist in the `set_directory` folder.

    Args:
        fun: a pure function of arrays (pytrees of arrays) and keyword-only static arguments.
        static_argnames: keyword arguments that are static (hashable, with a deterministic
            ``repr``); they are passed by keyword.
    """
    static_argnames = tuple(static_argnames)
    jitted = jax.jit(fun, static_argnames=static_argnames)
    packages = tuple(sorted({"mecanum_jax", fun.__module__.split(".")[0]}))  # whose source it traces
    memo: dict = {}

    @functools.wraps(fun)
    def call(*args, **kwargs):
        folder = _directory
        static = {k: kwargs.pop(k) for k in static_argnames if k in kwargs}
        leaves, tree = jax.tree.flatten((args, kwargs))
        if folder is None or any(isinstance(x, jax.core.Tracer) for x in leaves):
            return jitted(*args, **kwargs, **static)
        avals = tuple(_aval(x) for x in leaves)
        statics = tuple(sorted((k, repr(v)) for k, v in static.items()))
        key = (folder, tree, avals, statics)
        f = memo.get(key)
        if f is None:
            f = memo[key] = _load_or_trace(fun, jitted, static, tree, avals, statics, packages, folder)
        return f(*args, **kwargs)

    def stored(*args, **kwargs) -> bool:
        """Whether a call with arguments of these shapes (arrays or ``jax.ShapeDtypeStruct``)
        would find its trace, in this process or in the folder, without tracing."""
        folder = _directory
        if folder is None:
            return False
        static = {k: kwargs.pop(k) for k in static_argnames if k in kwargs}
        leaves, tree = jax.tree.flatten((args, kwargs))
        avals = tuple(_aval(x) for x in leaves)
        statics = tuple(sorted((k, repr(v)) for k, v in static.items()))
        return ((folder, tree, avals, statics) in memo
                or _entry(fun, tree, avals, statics, packages, folder).exists())

    call._cache_size = jitted._cache_size  # noqa: SLF001  (as jax.jit functions have it)
    call.stored = stored
    return call


def _entry(fun, tree, avals, statics, packages, folder) -> pathlib.Path:
    """The file of the trace of ``fun`` for these argument shapes and static arguments."""
    ident = repr((
        f"{fun.__module__}.{fun.__qualname__}", [(p, _source_hash(p)) for p in packages],
        jax.__version__, jax.lib.__version__, bool(jax.config.jax_enable_x64),
        str(jax.config.jax_default_matmul_precision), str(jax.config.jax_numpy_dtype_promotion),
        jax.default_backend(), str(tree), avals, statics,
    ))
    return folder / (hashlib.sha256(ident.encode()).hexdigest()[:40] + SUFFIX)


def _load_or_trace(fun, jitted, static, tree, avals, statics, packages, folder):
    """The compiled program of ``fun`` for these arguments, from ``folder`` or traced now."""
    from jax import export

    specs = [jax.ShapeDtypeStruct(s, np.dtype(d), weak_type=w) for s, d, w in avals]
    args, kwargs = jax.tree.unflatten(tree, specs)
    path = _entry(fun, tree, avals, statics, packages, folder)
    exp = None
    try:
        exp = export.deserialize(bytearray(path.read_bytes()))
        os.utime(path)  # least recently used: reading counts as use
    except Exception:  # noqa: BLE001  (absent, or damaged anywhere in the flatbuffer: trace again)
        exp = None
    if exp is None:
        try:
            exp = export.export(jax.jit(functools.partial(fun, **static)))(*args, **kwargs)
            blob = exp.serialize()
        except Exception:  # noqa: BLE001  (not exportable: plain jit for this process)
            return functools.partial(jitted, **static)
        try:
            write_bytes(path, bytes(blob))  # atomic: another process sees all of it or nothing
            _evict(folder, path)
        except OSError:
            pass  # a full or read-only cache folder costs a trace next time, nothing else
    # compiled once here (the compilation cache has it after the first process): a jitted
    # ``exp.call`` would be lowered again for arguments placed differently
    try:
        return jax.jit(exp.call).lower(*args, **kwargs).compile()
    except Exception:  # noqa: BLE001  (an entry of another build that does not lower here)
        return functools.partial(jitted, **static)
