"""Rewrite Sphinx roles in the packages' docstrings as the Markdown cross-references of the site.

``:func:`fit``` becomes ``[`fit`][identification.fit]``: the name is resolved where the
docstring stands (its class, its module's names and imports, an absolute or relative dotted
path) to the object it means, and that object to the public path under which the API
reference documents it (the package that re-exports it; of several, the one the object is
defined in). A name with no page (a private helper, another library's object) becomes plain
code, `name`. ``~a.b.c`` shows ``c``, as in Sphinx; ``title <target>`` shows ``title``.
An ``Example::`` literal block becomes a Google-style ``Examples:`` section holding a fenced
code block (``sh`` for a ``mecanum-jax`` command, ``python`` otherwise).

Only docstrings (string statements) are edited, nothing else in a file; the script is
idempotent (a tree with no roles left is not changed), so it is safe to run again on any tree:

    python docs/tools/sphinx_roles.py            # rewrite mecanum_jax/ and identification/
    python docs/tools/sphinx_roles.py --check    # list what it would change; exit 1 if anything

``tests/test_docstrings.py`` fails on any role or ``Example::`` left in a docstring.
"""

from __future__ import annotations

import argparse
import io
import pathlib
import re
import sys
import tokenize

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOPS = ("mecanum_jax", "identification")
# the documented packages: the API reference renders their public names (tests/_api_audit.py)
PACKAGES = ("mecanum_jax", "mecanum_jax.logs", "mecanum_jax.montecarlo", "mecanum_jax.testing", "identification",
            "identification.export")
ROLE = re.compile(r":(?:py:)?(?P<kind>func|class|meth|attr|data|mod|exc|obj|const|type|ref):`(?P<body>[^`]+)`")
EXTENSIONS = ("docs/hooks/griffe_pytree.py:PytreeDataclasses", "docs/hooks/griffe_signatures.py:PublicSignatures",
              "docs/hooks/griffe_attributes.py:AttributesInTable")
EXAMPLE = re.compile(r"^(?P<indent>[ \t]*)(?P<word>Examples?)::[ \t]*$", re.M)


# ---------------------------------------------------------------------------------------------
# the documented objects


def _load():
    import griffe

    # the extensions the site's build uses (mkdocs.yml), so that a name links only where a page shows it
    ext = griffe.load_extensions("griffe_public_redundant_aliases", *(str(ROOT / e) for e in EXTENSIONS))
    loader = griffe.GriffeLoader(extensions=ext, docstring_parser=griffe.Parser.google, search_paths=[str(ROOT)])
    for top in TOPS:
        loader.load(top)
    loader.resolve_aliases(implicit=False, external=None)
    return loader.modules_collection


def _target(obj):
    """The object an alias stands for (``None`` where it cannot be resolved: another library)."""
    import griffe

    try:
        return obj.final_target if obj.is_alias else obj
    except (griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def public_paths(modules) -> dict[str, str]:
    """``{canonical path: documented public path}`` for every documented object and its members."""
    candidates: dict[str, list[str]] = {}
    for pkg in PACKAGES:
        candidates.setdefault(pkg, []).append(pkg)
        mod = modules.get_member(pkg)
        for name, member in mod.members.items():
            if name.startswith("_") or not member.is_public:
                continue
            target = _target(member)
            if target is None or target.is_module:
                continue
            candidates.setdefault(target.path, []).append(f"{pkg}.{name}")
            if target.is_class:
                for mname, m in target.members.items():
                    if not mname.startswith("_") and not m.is_alias:
                        candidates.setdefault(m.path, []).append(f"{pkg}.{name}.{mname}")

    on_page = _on_a_page()
    candidates = {c: kept for c, ps in candidates.items() if (kept := [p for p in ps if on_page(p)])}

    def home(canonical: str, public: str) -> tuple[int, int]:
        pkg = next(p for p in sorted(PACKAGES, key=len, reverse=True) if public.startswith(p + ".") or public == p)
        inside = canonical == pkg or canonical.startswith(pkg + ".")
        return (-len(pkg) if inside else 0, len(public))

    return {c: min(ps, key=lambda p, c=c: home(c, p)) for c, ps in candidates.items()}


def _on_a_page():
    """A test: is this public path rendered by the API pages (``docs/api/*.md``, ``::: name`` each)?

    A name with no page yet (added to a package but not to its family's page) gets no link, so
    that the strict build does not fail on it (``tests/test_docs.py`` asks for its page).
    """
    shown, members = set(), set()
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        for m in re.finditer(r"^::: (\S+)[ \t]*\n((?:[ \t]+.*\n|[ \t]*\n)*)", page.read_text(), re.M):
            shown.add(m[1])
            if not re.search(r"^\s+members:\s*(false|\[\])", m[2], re.M):
                members.add(m[1])
    if not shown:  # no pages (another layout): every public name
        return lambda path: True

    def with_members(path: str) -> bool:
        if path in members:
            return True
        return path not in shown and "." in path and with_members(path.rsplit(".", 1)[0])

    return lambda path: path in shown or ("." in path and with_members(path.rsplit(".", 1)[0]))


# ---------------------------------------------------------------------------------------------
# resolving one name where its docstring stands


def _innermost(module, line: int):
    """The chain of objects (innermost first, the module last) whose source holds ``line``."""
    chain, scope = [module], module
    while True:
        inner = None
        for m in scope.members.values():
            if m.is_alias or not (m.is_class or m.is_function):
                continue
            if m.lineno is not None and m.endlineno is not None and m.lineno <= line <= m.endlineno:
                inner = m
                break
        if inner is None:
            return chain[::-1]
        chain.append(inner)
        scope = inner


def _member(obj, name: str):
    obj = _target(obj)
    if obj is None:
        return None
    members = obj.members
    if obj.is_class:
        try:
            members = obj.all_members
        except Exception:  # an unresolvable base: its own members only
            members = obj.members
    return members.get(name)


def _walk(obj, parts: list[str]):
    for part in parts:
        if obj is None:
            return None
        obj = _member(obj, part)
    return _target(obj) if obj is not None else None


def resolve(modules, chain, name: str):
    """The object ``name`` means inside ``chain`` (innermost first), or ``None``."""
    if name.startswith("."):  # relative to the module's package
        if not chain:
            return None
        module = chain[-1]
        pkg = module if module.is_package else module.parent
        dots = len(name) - len(name.lstrip("."))
        for _ in range(dots - 1):
            pkg = pkg.parent
        name = f"{pkg.path}.{name.lstrip('.')}"
    parts = name.split(".")
    for scope in chain:  # the class, the enclosing ones, the module
        if scope.is_function:
            continue
        first = _member(scope, parts[0])
        if first is not None:
            found = _walk(first, parts[1:]) if len(parts) > 1 else _target(first)
            if found is not None:
                return found
    if parts[0] in TOPS:  # an absolute path
        try:
            return _target(modules.get_member(name))
        except (KeyError, ValueError):
            return None
    return None


def reference(modules, public: dict[str, str], by_last: dict[str, list[str]], chain, kind: str, body: str) -> str:
    """The Markdown for one role."""
    body = body.strip()
    title = None
    m = re.match(r"(?s)(.*?)\s*<([^<>]+)>$", body)
    if m:
        title, body = m.group(1), m.group(2)
    plain = body.startswith("!")
    body = body.lstrip("!")
    short = body.startswith("~")
    name = body.lstrip("~")
    if kind in ("func", "meth") and name.endswith("()"):
        name = name[:-2]
    shown = title or (name.rsplit(".", 1)[-1] if short else name.lstrip("."))
    if plain or kind == "ref":
        return f"`{shown}`"
    obj = resolve(modules, chain, name)
    path = public.get(obj.path) if obj is not None else None
    if path is None and obj is None:  # not in scope there: a documented name that ends so, the shortest
        hits = sorted((p for p in by_last.get(name.rsplit(".", 1)[-1], []) if p.endswith("." + name.lstrip("."))),
                      key=lambda p: p.count("."))
        if hits and (len(hits) == 1 or hits[0].count(".") < hits[1].count(".")):
            path = hits[0]
    parts = name.lstrip(".").split(".")
    while path is None and len(parts) > 1:  # a member with no heading of its own: its class's
        parts.pop()
        obj = resolve(modules, chain, ".".join(parts))
        path = public.get(obj.path) if obj is not None and obj.is_class else None
    return f"[`{shown}`][{path}]" if path else f"`{shown}`"


# ---------------------------------------------------------------------------------------------
# Example:: blocks


def _examples(text: str) -> str:
    lines = text.split("\n")
    out, i = [], 0
    while i < len(lines):
        m = EXAMPLE.match(lines[i])
        if not m:
            out.append(lines[i])
            i += 1
            continue
        indent = m.group("indent")
        j = i + 1
        block = []
        while j < len(lines) and (not lines[j].strip() or len(lines[j]) - len(lines[j].lstrip()) > len(indent)):
            block.append(lines[j])
            j += 1
        while block and not block[-1].strip():
            block.pop()
            j -= 1
        code = [b for b in block if b.strip()]
        cut = min((len(b) - len(b.lstrip()) for b in code), default=0)
        body = [b[cut:] if b.strip() else "" for b in block]
        while body and not body[0]:
            body.pop(0)
        lang = "sh" if body and body[0].lstrip().startswith(("mecanum-jax", "$ ", "make ")) else "python"
        inner = indent + "    "
        out.append(f"{indent}Examples:")
        out.append(f"{inner}```{lang}")
        out += [inner + b if b else "" for b in body]
        out.append(f"{inner}```")
        i = j
    return "\n".join(out)


# ---------------------------------------------------------------------------------------------
# lines made longer than the line length are broken at a space (never inside a link or code)

WIDTH = 120  # ruff's line length (pyproject.toml)
ITEM = re.compile(r"^\s*[*\w.]+(?: \([^)]*\))?: ")
TOKEN = re.compile(r"\[`[^`]*`\]\[[^\]]*\]|``[^`]*``|`[^`]*`|\S+")


def _break(line: str, width: int) -> tuple[str, str] | None:
    """``line`` cut at the last space before ``width`` outside links and code, or ``None``."""
    best = None
    for m in TOKEN.finditer(line):
        if m.start() == 0 or line[m.start() - 1] != " " or not line[: m.start()].strip():
            continue
        if m.start() - 1 > width:
            break
        rest = line[m.start():]
        if re.match(r"[-*+#>|]|\d+[.)] ", rest):  # would start a list, heading, quote or table
            continue
        best = m.start()
    return (line[: best - 1].rstrip(), line[best:]) if best else None


def _joinable(line: str, indent: int) -> bool:
    """Whether ``line`` continues the paragraph of a line cut to ``indent`` (the cut part can go before it)."""
    if not line.strip() or len(line) - len(line.lstrip()) != indent or ITEM.match(line):
        return False
    text = line.strip()
    return not (re.match(r"[-*+#>|]|\d+[.)] |>>>|```|\.\. |\"\"\"", text) or re.fullmatch(r"\w[\w ]*:", text))


def _reflow(new: list[str], old: list[str], col: int) -> list[str]:
    lines, changed = list(new), [a != b for a, b in zip(new, old, strict=True)]
    out, fence, i = [], False, 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith("```"):
            fence = not fence
        offset = col if i == 0 else 0
        cut = _break(line, WIDTH - offset) if changed[i] and not fence and offset + len(line) > WIDTH else None
        if cut is not None:
            head, rest = cut
            indent = len(line) - len(line.lstrip())
            nxt = lines[i + 1] if i + 1 < len(lines) else ""
            if i == 0:  # the summary line: what follows lines up with the closing quotes
                indent = len(old[-1]) - len(old[-1].lstrip()) if len(old) > 1 else col
            elif nxt.strip() and len(nxt) - len(nxt.lstrip()) > indent:
                indent = len(nxt) - len(nxt.lstrip())  # a continuation of an Args: item
            elif ITEM.match(line):
                indent += 4
            if i > 0 and _joinable(nxt, indent):  # the same paragraph goes on: the rest joins it
                lines[i + 1] = " " * indent + rest + " " + nxt.lstrip()
                changed[i + 1] = True
            else:
                lines.insert(i + 1, " " * indent + rest)
                changed.insert(i + 1, True)
            line = head
        out.append(line)
        i += 1
    return out


# ---------------------------------------------------------------------------------------------
# files


def _module_path(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def docstrings(src: str):
    """``(start, end, line)`` offsets of each string statement (docstring) of a module's source."""
    offsets = [0]
    for line in src.splitlines(keepends=True):
        offsets.append(offsets[-1] + len(line))
    prev = None
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.STRING and prev in (None, tokenize.INDENT, tokenize.DEDENT, tokenize.NEWLINE):
            (r0, c0), (r1, c1) = tok.start, tok.end
            yield offsets[r0 - 1] + c0, offsets[r1 - 1] + c1, r0
        if tok.type not in (tokenize.COMMENT, tokenize.NL, tokenize.ENCODING):
            prev = tok.type


def convert(path: pathlib.Path, modules, public, by_last, module_name: str | None = None) -> str:
    """The source of ``path`` with its docstrings' roles rewritten (``module_name``: default from the path)."""
    src = path.read_text()
    module = None
    pieces, last = [], 0
    for start, end, line in docstrings(src):
        text = src[start:end]
        if not (ROLE.search(text) or EXAMPLE.search(text)):
            continue
        if module is None:
            try:
                module = modules.get_member(module_name or _module_path(path))
            except (KeyError, ValueError):  # a file griffe does not load: absolute names only
                module = False
        chain = _innermost(module, line) if module else []
        col = start - (src.rfind("\n", 0, start) + 1)
        lines = text.split("\n")
        out = [ROLE.sub(lambda m, chain=chain: reference(modules, public, by_last, chain, m["kind"], m["body"]), x)
               for x in lines]
        new = _examples("\n".join(_reflow(out, lines, col)))
        pieces += [src[last:start], new]
        last = end
    if not pieces:
        return src
    pieces.append(src[last:])
    return "".join(pieces)


def setup():
    """``(modules, public, by_last)``: the packages as griffe reads them, and their documented paths."""
    sys.path.insert(0, str(ROOT))
    modules = _load()
    public = public_paths(modules)
    by_last: dict[str, list[str]] = {}
    for p in sorted(set(public.values())):
        by_last.setdefault(p.rsplit(".", 1)[-1], []).append(p)
    return modules, public, {k: sorted(set(v)) for k, v in by_last.items()}


def leftovers(path: pathlib.Path) -> list[tuple[int, str]]:
    """``(line, text)`` of each Sphinx role or ``Example::`` left in the docstrings of one file."""
    src = path.read_text()
    out = []
    try:
        found = list(docstrings(src))
    except (tokenize.TokenError, SyntaxError, IndentationError) as e:  # not Python (yet): left alone
        print(f"skipped {path.relative_to(ROOT)}: {e}", file=sys.stderr)
        return []
    for start, end, line in found:
        text = src[start:end]
        for m in [*ROLE.finditer(text), *EXAMPLE.finditer(text)]:
            out.append((line + text.count("\n", 0, m.start()), m.group(0).strip()))
    return sorted(out)


def files(tops=TOPS):
    for top in tops:
        yield from sorted((ROOT / top).rglob("*.py"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="change nothing; list the files that would change")
    args = ap.parse_args(argv)
    todo = [p for p in files() if leftovers(p)]
    if not todo:
        print("no Sphinx roles or Example:: blocks left")
        return 0
    modules, public, by_last = setup()
    for path in todo:
        new = convert(path, modules, public, by_last)
        rel = path.relative_to(ROOT)
        if args.check:
            print(f"would rewrite {rel}")
        else:
            path.write_text(new)
            print(f"rewrote {rel}")
    return 1 if args.check else 0


if __name__ == "__main__":
    sys.exit(main())
