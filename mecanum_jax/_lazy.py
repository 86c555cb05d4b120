"""Lazy re-exports: a package's public names load their module on first use (PEP 562).

The ecosystem's convention (SPEC 1 of the scientific Python projects, as ``lazy_loader.attach``
does it, in a few lines and no dependency): the package defines ``__getattr__`` and ``__dir__``
from a map of public name -> private module, and keeps ``from ._x import Y as Y`` lines under
``typing.TYPE_CHECKING`` for type checkers and editors. ``import mecanum_jax`` then imports no
JAX, so ``mecanum-jax --help`` and ``mecanum-jax log-info`` start without it; the first use of a
name (``mecanum_jax.simulate``, ``from mecanum_jax import simulate``) imports its module, once.
"""

import importlib
import sys
from collections.abc import Callable, Iterable


def attach(package: str, names: dict[str, str], eager: Iterable[str] = ()
           ) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package``.

    Args:
        package: the package's ``__name__``.
        names: public name -> the module defining it, relative to the package the module
            ``package`` is in (``"_dynamics"``),
            or ``"_dynamics:private_name"`` where the public name is an alias.
        eager: public names the package defines itself (in ``__all__`` and ``dir()`` too).

    Returns:
        The module-level ``__getattr__`` (caches each name in the package's namespace, so
        it runs once per name), ``__dir__`` (the public names plus what the package holds)
        and ``__all__`` (sorted public names).
    """
    public = sorted({*names, *eager})

    def __getattr__(name: str) -> object:
        where = names.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module, _, attr = where.partition(":")
        here = sys.modules[package]
        value = getattr(importlib.import_module("." + module, here.__package__), attr or name)
        setattr(here, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted({*public, *vars(sys.modules[package])})

    return __getattr__, __dir__, public
