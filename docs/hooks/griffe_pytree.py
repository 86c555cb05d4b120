"""Griffe extension: signatures for the classes griffe cannot see are dataclasses.

``mecanum_jax.montecarlo`` builds its settings and references with its own decorator
(``@pytree``: a frozen dataclass registered as a JAX pytree), and ``RolloutResult`` is a
``NamedTuple``. Griffe reads code without running it, so it gives neither an ``__init__``;
this extension adds one from the class's annotated fields, in order, with their defaults, as
griffe's own dataclass support does for ``@dataclasses.dataclass``.
"""

from __future__ import annotations

from typing import Any

import griffe


def _is_pytree_dataclass(cls: griffe.Class) -> bool:
    for d in cls.decorators:
        text = str(d.value)
        if text == "pytree" or text.startswith(("pytree(", "functools.partial(pytree")) or text.endswith(".pytree"):
            return True
    return False


def _is_namedtuple(cls: griffe.Class) -> bool:
    return any(str(b).split(".")[-1] == "NamedTuple" for b in cls.bases)


class PytreeDataclasses(griffe.Extension):
    """Adds ``__init__`` to ``@pytree`` dataclasses and ``NamedTuple`` classes."""

    def on_class_members(self, *, cls: griffe.Class, **kwargs: Any) -> None:
        if "__init__" in cls.members or not (_is_pytree_dataclass(cls) or _is_namedtuple(cls)):
            return
        params = [griffe.Parameter("self", kind=griffe.ParameterKind.positional_or_keyword)]
        for member in cls.members.values():
            if member.is_alias or not member.is_attribute or member.annotation is None:
                continue
            if "class-attribute" in member.labels and "instance-attribute" not in member.labels:
                continue
            if str(member.annotation).startswith(("ClassVar", "typing.ClassVar")):
                continue
            params.append(griffe.Parameter(member.name, annotation=member.annotation,
                                           kind=griffe.ParameterKind.positional_or_keyword,
                                           default=member.value))
        init = griffe.Function("__init__", lineno=0, endlineno=0, parent=cls,
                               parameters=griffe.Parameters(*params), returns="None")
        cls.set_member("__init__", init)
        cls.labels.add("dataclass")
