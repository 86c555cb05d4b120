"""The package boundaries of the README's Layout section, enforced.

Packages: the core (modules directly under ``mecanum_jax/``), ``mecanum_jax.logs``,
``mecanum_jax.montecarlo``, ``mecanum_jax.cli``, ``identification`` and its subpackages
``identification.calibration``, ``identification.design`` and ``identification.export``.

* No package imports another package's underscore modules: a sister uses public names or
  ``mecanum_jax.internal`` (documented as unstable).
* The core imports none of ``logs``, ``montecarlo``, ``cli``, ``identification``.
* Only ``cli`` imports ``identification``; nothing imports ``cli``.
* ``logs`` imports neither ``montecarlo`` nor ``identification``; ``montecarlo`` imports
  neither ``logs`` nor ``identification``.
* ``identification``'s subpackages may use its underscore modules (the shared fitting
  engine), never each other's; ``identification`` itself uses only their public names.
* ``identification`` (subpackages included) imports no ``mcap``: writing and reading MCAP
  stays in ``mecanum_jax.logs``.
* No import cycles between modules (function-local imports count; ``if TYPE_CHECKING:`` ones
  do not), and no module uses another module's underscore name.
"""

from __future__ import annotations

import ast
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.calibration",
            "identification.design", "identification.export", "identification", "mecanum_jax")
IDENTIFICATION = {"identification", "identification.calibration", "identification.design", "identification.export"}
FORBIDDEN = {  # package -> packages it may not import at all
    "mecanum_jax": {"mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.cli", *IDENTIFICATION},
    "mecanum_jax.logs": {"mecanum_jax.montecarlo", "mecanum_jax.cli", *IDENTIFICATION},
    "mecanum_jax.montecarlo": {"mecanum_jax.logs", "mecanum_jax.cli", *IDENTIFICATION},
    "identification": {"mecanum_jax.montecarlo", "mecanum_jax.cli"},
    "identification.calibration": {"mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.design"},
    "identification.design": {"mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.calibration"},
    "identification.export": {"mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.calibration",
                              "identification.design"},
    "mecanum_jax.cli": set(),
}
PRIVATE_OK = {  # package -> packages whose underscore modules it may import (its parent's engine)
    "identification.calibration": {"identification"},
    "identification.design": {"identification"},
    "identification.export": {"identification"},
}


def package_of(module: str) -> str:
    """The package a dotted module name belongs to (the core is ``mecanum_jax``)."""
    return next(p for p in PACKAGES if module == p or module.startswith(p + "."))


def module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: pathlib.Path) -> list[tuple[int, str]]:
    """Absolute dotted names imported by a file (relative imports resolved), with line numbers."""
    mod = module_name(path)
    pkg_parts = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg_parts[: len(pkg_parts) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((node.lineno, target))
            # `from pkg import _module` imports a module too
            out += [(node.lineno, f"{target}.{a.name}") for a in node.names if a.name.startswith("_")]
    return [(n, t) for n, t in out if t.split(".")[0] in ("mecanum_jax", "identification")]


def package_files():
    for top in ("mecanum_jax", "identification"):
        yield from sorted((ROOT / top).rglob("*.py"))


def third_party_imports(path: pathlib.Path) -> list[tuple[int, str]]:
    """Top-level names of every module a file imports (``import a.b`` -> ``a``), with line numbers."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name.split(".")[0]) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def violations():
    found = []
    for path in package_files():
        here = package_of(module_name(path))
        for line, target in imports_of(path):
            there = package_of(target)
            where = f"{path.relative_to(ROOT)}:{line} imports {target}"
            if there in FORBIDDEN[here]:
                found.append(f"{where} ({here} may not import {there})")
            elif there != here and there not in PRIVATE_OK.get(here, ()):
                inner = target[len(there):].lstrip(".").split(".")
                if any(part.startswith("_") for part in inner if part):
                    found.append(f"{where} (an underscore module of {there}; use its public names or "
                                 "mecanum_jax.internal)")
            if there in IDENTIFICATION and here not in IDENTIFICATION | {"mecanum_jax.cli"}:
                found.append(f"{where} (only mecanum_jax.cli imports identification)")
            if there == "mecanum_jax.cli" and here != "mecanum_jax.cli":
                found.append(f"{where} (nothing imports the cli)")
        if here in IDENTIFICATION:
            found += [f"{path.relative_to(ROOT)}:{line} imports mcap (identification reads and writes logs "
                      "through mecanum_jax.logs)" for line, top in third_party_imports(path) if top == "mcap"]
    return found


def test_package_boundaries():
    assert violations() == []


def test_the_checker_catches_a_private_import(tmp_path, monkeypatch):
    """The scan itself works: a sister's underscore import and a core -> logs import are found."""
    (tmp_path / "identification").mkdir()
    (tmp_path / "mecanum_jax").mkdir()
    (tmp_path / "identification" / "x.py").write_text("from mecanum_jax._dynamics import forward_dynamics\n")
    (tmp_path / "mecanum_jax" / "_y.py").write_text("from .logs import read_log\nfrom . import _params\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = violations()
    assert len(found) == 2, found
    assert "underscore module" in found[0] or "underscore module" in found[1]
    assert any("may not import mecanum_jax.logs" in f for f in found)


def test_the_checker_keeps_the_subpackages_apart(tmp_path, monkeypatch):
    """A subpackage may use its parent's engine but not a sibling's underscore modules; no mcap."""
    for d in ("identification/calibration", "identification/design", "mecanum_jax"):
        (tmp_path / d).mkdir(parents=True)
    (tmp_path / "identification" / "calibration" / "_a.py").write_text(
        "from .._lm import solve\nfrom ..design._plan import Plan\n")
    (tmp_path / "identification" / "design" / "_b.py").write_text("import mcap.writer\nfrom .. import _lm\n")
    (tmp_path / "identification" / "_c.py").write_text("from .calibration._fit import calibrate\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = violations()
    assert len(found) == 3, found
    assert any("may not import identification.design" in f for f in found)
    assert any("imports mcap" in f for f in found)
    assert any("_c.py" in f and "underscore module of identification.calibration" in f for f in found)


# --- the module graph: cycles and underscore names -------------------------------------------

def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_nodes(tree: ast.AST):
    """Every node of a module except what sits under ``if TYPE_CHECKING:`` (never run)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                stack.extend(child.orelse)
                continue
            stack.append(child)


def _modules() -> dict[str, pathlib.Path]:
    return {module_name(p): p for p in package_files()}


def _resolve(path: pathlib.Path, node: ast.ImportFrom) -> str:
    mod = module_name(path)
    pkg_parts = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
    if not node.level:
        return node.module or ""
    base = pkg_parts[: len(pkg_parts) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _package_exports(modules: dict[str, pathlib.Path]) -> dict[str, dict[str, str]]:
    """package -> {public name: the module that defines it}, from its ``__init__``'s imports
    (the lazy ones under ``TYPE_CHECKING`` included: a use of the name imports that module)."""
    out = {}
    for mod, path in modules.items():
        if path.name != "__init__.py":
            continue
        names = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level:
                target = _resolve(path, node)
                for a in node.names:
                    names[a.asname or a.name] = f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target
        out[mod] = names
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the project modules it imports when it runs (function-local imports included)."""
    modules = _modules()
    exports = _package_exports(modules)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, path in modules.items():
        for node in _runtime_nodes(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                graph[mod] |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(path, node)
                for a in node.names:
                    if f"{target}.{a.name}" in modules:
                        graph[mod].add(f"{target}.{a.name}")
                    elif target in modules:
                        graph[mod].add(exports.get(target, {}).get(a.name, target))
        graph[mod].discard(mod)
    return graph


def import_cycles() -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    graph = import_graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def underscore_names() -> list[str]:
    """Every use of another module's underscore name: ``from m import _x`` (``_x`` not a module)
    and ``m._x`` on an imported module ``m``."""
    modules = _modules()
    found = []
    for path in modules.values():
        tree = ast.parse(path.read_text(), str(path))
        aliases = {}  # local name -> project module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(path, node)
                for a in node.names:
                    if f"{target}.{a.name}" in modules:
                        aliases[a.asname or a.name] = f"{target}.{a.name}"
                    elif target in modules and a.name.startswith("_") and not a.name.startswith("__"):
                        found.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {a.name} from {target}")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in modules and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")
                    and f"{aliases[node.value.id]}.{node.attr}" not in modules):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} uses {node.attr} of "
                             f"{aliases[node.value.id]}")
    return found


def test_no_import_cycles():
    """No two modules import each other, directly or around a circle, even inside a function."""
    assert import_cycles() == []


def test_no_underscore_names_across_modules():
    """A name with a leading underscore belongs to its module: no other module imports it."""
    assert underscore_names() == []


def test_the_checker_finds_a_cycle_and_an_underscore_name(tmp_path, monkeypatch):
    """The scans themselves work: a planted circle of three modules (one link a function-local
    import, one through a package's lazy re-export) and planted underscore names are found; an
    import under ``if TYPE_CHECKING:`` makes no link."""
    pkg = tmp_path / "mecanum_jax"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("TYPE_CHECKING = False\nif TYPE_CHECKING:\n    from ._c import C as C\n")
    (pkg / "_a.py").write_text("from ._b import b\n")
    (pkg / "_b.py").write_text("def b():\n    from mecanum_jax import C\n    return C\n")
    (pkg / "_c.py").write_text("from . import _a\nC = _a\n")
    (pkg / "_d.py").write_text("TYPE_CHECKING = False\nif TYPE_CHECKING:\n    from ._e import E\n"
                               "from ._c import _hidden\nfrom . import _a as a\nx = a._secret\n")
    (pkg / "_e.py").write_text("from ._d import x\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert import_cycles() == [["mecanum_jax._a", "mecanum_jax._b", "mecanum_jax._c"]]
    found = underscore_names()
    assert len(found) == 2, found
    assert any("_hidden from mecanum_jax._c" in f for f in found)
    assert any("_secret of mecanum_jax._a" in f for f in found)
