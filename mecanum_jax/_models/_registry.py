"""The table of models by name, ``MODELS``, and [`model_of`][mecanum_jax.model_of] (a name or a model -> the model).

A new model is one line of ``_WHERE`` and its module. Each entry loads its module on first
use, so the names are known without JAX (the command line's ``--help`` lists them).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping

from .._errors import OptionError
from ._base import Model

_WHERE = {  # name -> "module:class" of its implementation, in this package
    "paper": "_paper:PaperModel",
    "rolling": "_rolling:RollingModel",
}
_NAMES = tuple(_WHERE)


class _Models(Mapping):
    """A read-only mapping name -> [`Model`][mecanum_jax.Model], each model made on first use."""

    def __init__(self) -> None:
        self._made: dict[str, Model] = {}

    def __getitem__(self, name: str) -> Model:
        model = self._made.get(name)
        if model is None:
            module, _, cls = _WHERE[name].partition(":")
            model = self._made[name] = getattr(importlib.import_module("." + module, __package__), cls)()
        return model

    def __iter__(self) -> Iterator[str]:
        return iter(_NAMES)

    def __len__(self) -> int:
        return len(_NAMES)

    def __repr__(self) -> str:
        return "MODELS(" + ", ".join(repr(n) for n in _NAMES) + ")"


MODELS: Mapping[str, Model] = _Models()
"""The dynamics models by name (read-only; iterating gives the names).

* ``"paper"``: the printed model of [HR2017], (3.28)-(3.29) (``PaperModel``);
* ``"rolling"``: the corrected rolling-without-slip model (``RollingModel``).

Example:
    >>> import mecanum_jax as mj
    >>> tuple(mj.MODELS)
    ('paper', 'rolling')
    >>> mj.MODELS["paper"].n_dof
    4
"""


def model_of(model: str | Model) -> Model:
    """The model named ``model`` (or ``model`` itself if it is a [`Model`][mecanum_jax.Model]).

    Args:
        model: a name in ``MODELS`` ('paper' or 'rolling') or a ``Model``.

    Returns:
        The ``Model``.

    Raises:
        OptionError: ``model`` is neither a ``Model`` nor a name in ``MODELS``.

    Example:
        >>> import mecanum_jax as mj
        >>> mj.model_of("rolling").n_dof
        3
    """
    if isinstance(model, Model):
        return model
    if model not in _NAMES:
        raise OptionError("model", model, "must be one of " + ", ".join(repr(c) for c in _NAMES))
    return MODELS[model]


def check_model(model: str | Model) -> str:
    """The name of ``model`` (a name or a [`Model`][mecanum_jax.Model]); ``OptionError`` for an unknown name."""
    return model_of(model).name
