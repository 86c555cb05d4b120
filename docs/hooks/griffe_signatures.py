"""Griffe extension: public signatures show values, never private helpers.

Griffe reads code without running it, so a signature shows a default as it is written. Where
that is a private name, the page would show a helper the reader cannot look up:

- a dataclass field made by a private field helper (``x: str = _f("rad", "help", ...)``, a
  ``dataclasses.field`` with CLI metadata) shows the default it passes (``x: str = "rad"``);
- a default that is a private module constant (``plant: Plant = _PLANT0``, frozen defaults
  kept at module level) shows the constant's value (``plant: Plant = Plant()``);
- a private dataclass field (``_fit: dict = dataclasses.field(...)``, filled in by the
  library, never by a caller) is left out of the class's signature;
- a default or a module constant's value that names constants the reference does not
  document (``dt: float = DEFAULT_TIMESTEP``, ``FIXABLE = (*INERTIAS, *FRICTION_KEYS)``)
  shows the value itself where it is a plain literal (numbers, strings, tuples of them),
  read from the imported module (``dt: float = 0.0005``);
- a module attribute whose value calls a private helper (``MODELS = _Models()``) shows its
  type instead of the value, and an instance attribute computed in ``__init__``
  (``self.problem = one_line(problem)``) no value.

``tests/test_docstrings.py`` checks that no rendered signature names a private helper.
"""

from __future__ import annotations

import ast
import functools
import importlib
import json
import pathlib
import re
from typing import Any

import griffe

_PRIVATE = re.compile(r"(?<![\w.])_[A-Za-z]\w*")


@functools.cache
def _constants(path: str) -> dict[str, str]:
    """``{name: source of its value}`` of the module-level assignments of one file (tuples too)."""
    out: dict[str, str] = {}
    try:
        tree = ast.parse(open(path, encoding="utf-8").read())
    except (OSError, SyntaxError):
        return out
    for node in tree.body:
        if isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    out[target.id] = ast.unparse(node.value)
                elif isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple):
                    for t, v in zip(target.elts, node.value.elts, strict=False):
                        if isinstance(t, ast.Name):
                            out[t.id] = ast.unparse(v)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value is not None:
            out[node.target.id] = ast.unparse(node.value)
    return out


def _field_default(value: Any) -> str | None:
    """The default a private field helper's call passes (first argument or ``default=``)."""
    if not isinstance(value, griffe.ExprCall):
        return None
    name = str(value.function)
    if not name.startswith("_"):
        return None
    for arg in value.arguments:
        if isinstance(arg, griffe.ExprKeyword):
            if arg.name == "default":
                return str(arg.value)
        else:
            return str(arg)
    return None


def _module_file(obj: griffe.Object) -> str | None:
    module = obj if obj.is_module else obj.module
    path = module.filepath
    return str(path) if isinstance(path, (str, pathlib.Path)) else None


def _show(value: Any, obj: griffe.Object) -> Any:
    """``value`` with a private module constant replaced by its value (or a field helper's default)."""
    default = _field_default(value)
    if default is not None:
        return default
    text = str(value) if value is not None else ""
    if not _PRIVATE.fullmatch(text):
        return value
    path = _module_file(obj)
    found = _constants(path).get(text) if path else None
    return found if found is not None and not _PRIVATE.search(found) else value


PACKAGES = ("mecanum_jax", "mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.testing", "identification",
            "identification.export")  # the documented packages (tests/_api_audit.py)
_NAMES = re.compile(r"[A-Za-z_][\w.]*")


@functools.cache
def _documented() -> frozenset[str]:
    """The public names of the documented packages (a constant under one of them keeps its name)."""
    out = set()
    for pkg in PACKAGES:
        try:
            module = importlib.import_module(pkg)
        except ImportError:
            continue
        out |= {n for n in getattr(module, "__all__", dir(module)) if not n.startswith("_")}
    return frozenset(out)


def _plain(value: Any, depth: int = 0) -> bool:
    if isinstance(value, (bool, int, float, str)) or value is None:
        return True
    if isinstance(value, (tuple, list, frozenset)) and depth < 2:
        return all(_plain(v, depth + 1) for v in value)
    return False


def _literal(text: str, obj: griffe.Object) -> str | None:
    """The value of the expression ``text`` in ``obj``'s module, where it is a short plain literal."""
    names = {n.split(".")[0] for n in _NAMES.findall(re.sub(r"(['\"]).*?\1", "", text))}
    names -= {"True", "False", "None"}
    if not names or names & _documented() and _NAMES.fullmatch(text):
        return None
    module = obj if obj.is_module else obj.module
    try:
        namespace = vars(importlib.import_module(module.path))
        value = eval(text, dict(namespace))  # a name or a tuple of names, as written in the source
    except Exception:
        return None
    shown = _source(value) if _plain(value) else ""
    return shown if shown and len(shown) <= 160 else None


def _source(value: Any) -> str:
    """``value`` as the signatures write it (strings in double quotes)."""
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (tuple, list)):
        inner = ", ".join(_source(v) for v in value)
        return f"({inner},)" if isinstance(value, tuple) and len(value) == 1 else \
            (f"({inner})" if isinstance(value, tuple) else f"[{inner}]")
    return repr(value)


class PublicSignatures(griffe.Extension):
    """Rewrites private defaults of every function and attribute as described above."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        self._visit(pkg)

    def _visit(self, obj: griffe.Object) -> None:
        for member in list(obj.members.values()):
            if member.is_alias:
                continue
            if member.is_function:
                self._function(member)
            elif member.is_attribute:
                self._attribute(member)
            elif member.is_class or member.is_module:
                self._visit(member)

    def _function(self, fn: griffe.Function) -> None:
        for p in fn.parameters:
            p.default = _show(p.default, fn)
            if p.default is not None and not isinstance(p.default, str):
                p.default = _literal(str(p.default), fn) or p.default

    def _attribute(self, attr: griffe.Attribute) -> None:
        if attr.name.startswith("_") and attr.parent is not None and attr.parent.is_class \
                and isinstance(attr.value, griffe.ExprCall) and str(attr.value.function).endswith("field"):
            # an internal field: griffe's dataclass support leaves it out of __init__ with init=False
            call = ast.parse(str(attr.value), mode="eval").body
            call.keywords = [k for k in call.keywords if k.arg != "init"] + [ast.keyword("init", ast.Constant(False))]
            attr.value = griffe.get_expression(call, parent=attr.parent)
            return
        value = _show(attr.value, attr)
        if value is not attr.value:
            attr.value = value
        elif "instance-attribute" in attr.labels and "class-attribute" not in attr.labels \
                and isinstance(attr.value, griffe.Expr) and attr.parent is not None and attr.parent.is_class:
            attr.value = None  # computed in __init__: the signature and the docstring say what it is
        elif attr.value is not None and not isinstance(attr.value, str) \
                and (literal := _literal(str(attr.value), attr)) is not None:
            attr.value = literal
        elif attr.value is not None and attr.parent is not None and attr.parent.is_module \
                and _PRIVATE.search(str(attr.value)):
            if attr.annotation is None and isinstance(attr.value, griffe.ExprCall) \
                    and not _PRIVATE.search(str(attr.value.function)):
                attr.annotation = attr.value.function
            attr.value = None
