"""The package boundaries of the README's Layout section, enforced.

Packages: the core (modules directly under ``mecanum_jax/``), ``mecanum_jax.logs``,
``mecanum_jax.montecarlo``, ``mecanum_jax.cli``, ``identification`` and its subpackages
``identification.calibration`` and ``identification.design``.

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
"""

from __future__ import annotations

import ast
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.calibration",
            "identification.design", "identification", "mecanum_jax")
IDENTIFICATION = {"identification", "identification.calibration", "identification.design"}
FORBIDDEN = {  # package -> packages it may not import at all
    "mecanum_jax": {"mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.cli", *IDENTIFICATION},
    "mecanum_jax.logs": {"mecanum_jax.montecarlo", "mecanum_jax.cli", *IDENTIFICATION},
    "mecanum_jax.montecarlo": {"mecanum_jax.logs", "mecanum_jax.cli", *IDENTIFICATION},
    "identification": {"mecanum_jax.montecarlo", "mecanum_jax.cli"},
    "identification.calibration": {"mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.design"},
    "identification.design": {"mecanum_jax.montecarlo", "mecanum_jax.cli", "identification.calibration"},
    "mecanum_jax.cli": set(),
}
PRIVATE_OK = {  # package -> packages whose underscore modules it may import (its parent's engine)
    "identification.calibration": {"identification"},
    "identification.design": {"identification"},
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
