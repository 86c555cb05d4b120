"""The public names of the documented packages, and what their docstrings lack.

Used by ``tests/test_docs.py``; runnable by hand: ``.venv/bin/python tests/_api_audit.py`` lists
every public name whose docstring falls short.
A public name is one in the package's ``__all__`` or, where there is none, one it re-exports
with a redundant alias (``from ._x import y as y``) or defines without a leading underscore:
the rule ``griffe-public-redundant-aliases`` gives mkdocstrings.
"""

from __future__ import annotations

import sys

PACKAGES = ("mecanum_jax", "mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.testing", "identification",
            "identification.export")
NOT_API = ("mecanum_jax.internal", "mecanum_jax.cli")


def _loader():
    import griffe

    extensions = griffe.load_extensions("griffe_public_redundant_aliases",
                                        str(_root() / "docs/hooks/griffe_pytree.py") + ":PytreeDataclasses")
    return griffe.GriffeLoader(extensions=extensions, docstring_parser=griffe.Parser.google,
                               search_paths=[str(_root())])


def _root():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[1]


def public_objects() -> dict[str, object]:
    """``{"package.name": griffe object}`` for every public name of :data:`PACKAGES` (modules aside)."""
    import griffe

    loader = _loader()
    out = {}
    for top in ("mecanum_jax", "identification"):
        loader.load(top)
    loader.resolve_aliases(implicit=False, external=None)
    for pkg in PACKAGES:
        mod = loader.modules_collection.get_member(pkg)
        for name, member in mod.members.items():
            if name.startswith("_") or not member.is_public:
                continue
            try:
                is_module = member.is_module
            except griffe.AliasResolutionError:
                is_module = False
            if is_module:
                continue
            out[f"{pkg}.{name}"] = member
    return out


def problems(obj) -> list[str]:
    """What the docstring of one public object lacks (empty when it is complete)."""
    import griffe

    try:
        target = obj.final_target if obj.is_alias else obj
    except griffe.AliasResolutionError as e:
        return [f"cannot be resolved: {e}"]
    doc = target.docstring
    if doc is None or not doc.value.strip():
        return ["no docstring"]
    out = []
    sections = doc.parse(griffe.Parser.google, warnings=False)
    kinds = {s.kind.value for s in sections}
    summary = doc.value.strip().splitlines()[0]
    if len(summary.split()) < 3:
        out.append(f"summary line too short: {summary!r}")
    if target.is_function or (target.is_class and "__init__" in target.all_members):
        fn = target if target.is_function else None
        if fn is None:
            continue_ = target.all_members["__init__"]
            fn = continue_.final_target if continue_.is_alias else continue_
        params = [p.name for p in fn.parameters if p.name not in ("self", "cls") and not p.name.startswith("_")]
        if params:
            documented = set()
            for s in sections:
                if s.kind.value in ("parameters", "attributes", "other parameters"):
                    documented |= {x.name.lstrip("*") for x in s.value}
            missing = [p for p in params if p not in documented]
            if missing:
                out.append(f"arguments not documented: {', '.join(missing)}")
    del kinds
    return out


if __name__ == "__main__":
    objs = public_objects()
    bad = 0
    for name, obj in sorted(objs.items()):
        p = problems(obj)
        if p:
            bad += 1
            print(f"{name}: {'; '.join(p)}")
    print(f"{len(objs)} public names, {bad} with problems", file=sys.stderr)
