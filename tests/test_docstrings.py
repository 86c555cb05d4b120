"""Docstrings in the site's own syntax, and API pages a reader can use.

The packages' docstrings cross-reference in Markdown as mkdocstrings renders it
(``[`fit`][identification.fit]``), never with Sphinx roles (``:func:`fit```) or
``Example::`` blocks; ``docs/tools/sphinx_roles.py`` rewrites old ones (and is checked here to
be idempotent). On the built API pages, no signature names a private helper or a private
default, the signatures' type aliases are links, and each main function shows an example.
"""

from __future__ import annotations

import html
import importlib.util
import pathlib
import re

import pytest
from test_docs import site  # noqa: F401  (the session's built site, shared with tests/test_docs.py)

ROOT = pathlib.Path(__file__).resolve().parents[1]
PRIVATE = re.compile(r"(?<![\w.])_[A-Za-z]\w*")
ALIASES = ("ArrayLike", "Body", "Matrix4", "Scalar", "Smoothing", "Torque", "Wheels")
# the main functions: each has an Examples section with a `>>>` block (rendered as code)
MAIN = ("mecanum_jax.simulate", "mecanum_jax.step", "mecanum_jax.forward_dynamics", "mecanum_jax.inverse_dynamics",
        "mecanum_jax.jacobian", "mecanum_jax.multisine", "mecanum_jax.montecarlo.rollout",
        "mecanum_jax.montecarlo.run_study", "mecanum_jax.logs.read_log", "mecanum_jax.logs.write_log",
        "mecanum_jax.logs.simulate_log", "mecanum_jax.logs.inspect_log", "identification.fit",
        "identification.FitResult.validate", "identification.calibrate", "identification.design_excitation",
        "identification.export.robot_from", "identification.export.export_mjcf",
        "identification.export.export_urdf", "identification.export.simulate_mujoco")


def _tool():
    spec = importlib.util.spec_from_file_location("sphinx_roles", ROOT / "docs/tools/sphinx_roles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------------------------------------
# the source: no Sphinx roles, and the converter


def test_no_sphinx_role_or_example_block_in_a_docstring():
    tool = _tool()
    left = [f"{p.relative_to(ROOT)}:{line}: {text}" for p in tool.files() for line, text in tool.leftovers(p)]
    assert not left, ("Sphinx roles in docstrings (run `python docs/tools/sphinx_roles.py`):\n"
                      + "\n".join(left[:40]))


def test_the_converter_resolves_names_where_they_stand_and_is_idempotent(tmp_path):
    tool = _tool()
    modules, public, by_last = tool.setup()
    source = (ROOT / "mecanum_jax/_simulate.py").read_text()
    rest = source.split("\n", 1)[1]
    roles = ('"""See :func:`simulate`, :class:`~mecanum_jax.logs.Log`, :meth:`identification.FitResult.validate`, '
             ":func:`check_call` and :class:`jax.Array`.")
    path = tmp_path / "_simulate.py"
    path.write_text(roles + "\n" + rest)
    once = tool.convert(path, modules, public, by_last, module_name="mecanum_jax._simulate")
    head = once[: len(once) - len(rest)]  # the rewritten first line (broken where it grew too long)
    assert "[`simulate`][mecanum_jax.simulate]" in head  # a name the module imports: its public path
    assert "[`Log`][mecanum_jax.logs.Log]" in head  # ~: the last component shown
    assert "[`identification.FitResult.validate`][identification.FitResult.validate]" in head
    assert "`check_call`" in head and "[`check_call`]" not in head  # a private helper: plain code
    assert "`jax.Array`" in head and "][jax" not in head  # another library: plain code
    assert once.endswith("\n" + rest) and all(len(line) <= tool.WIDTH for line in head.splitlines())
    path.write_text(once)
    assert tool.convert(path, modules, public, by_last, module_name="mecanum_jax._simulate") == once
    assert not tool.leftovers(path)


def test_the_converter_links_only_what_the_api_pages_show():
    on_page = _tool()._on_a_page()
    assert on_page("mecanum_jax.simulate") and on_page("mecanum_jax.State.from_body")
    assert on_page("mecanum_jax.testing.check_param_grads")  # a module's page shows its members
    assert on_page("identification.RobotDescription")  # a short entry (members: false) ...
    assert not on_page("identification.RobotDescription.k")  # ... without its members
    assert not on_page("mecanum_jax.no_such_name") and not on_page("mecanum_jax._simulate.simulate")


def test_the_converter_rewrites_example_blocks_and_keeps_lines_short(tmp_path):
    tool = _tool()
    text = ('def f():\n    """Do it; the long reference :class:`~mecanum_jax.logs.ReadOptions` and the other one'
            " :func:`~mecanum_jax.logs.read_log` make this line too long.\n\n    Example::\n\n"
            '        mecanum-jax log-info run.mcap\n\n    Returns:\n        None.\n    """\n')
    path = tmp_path / "m.py"
    path.write_text(text)
    modules, public, by_last = tool.setup()
    out = tool.convert(path, modules, public, by_last, module_name="mecanum_jax.logs")
    assert "Examples:\n        ```sh\n        mecanum-jax log-info run.mcap\n        ```\n" in out
    assert all(len(line) <= tool.WIDTH for line in out.splitlines())
    assert "[`ReadOptions`][mecanum_jax.logs.ReadOptions]" in out and "Returns:\n        None." in out
    compile(out, "m.py", "exec")


# ---------------------------------------------------------------------------------------------
# the rendered API pages


def _signatures(site):  # noqa: F811
    for page in sorted((site / "api").glob("*.html")):
        text = page.read_text()
        for m in re.finditer(r'<div class="doc-signature[^>]*>(.*?)</div>', text, re.S):
            yield page.name, m.group(1)


def test_no_signature_shows_a_private_helper_or_default(site):  # noqa: F811
    bad = []
    for page, sig in _signatures(site):
        plain = html.unescape(re.sub(r"<[^>]+>", "", sig))
        names = sorted(set(PRIVATE.findall(plain)))
        # a constant the reference does not document, shown by name (the reader cannot look it up)
        names += sorted({t for t in re.findall(r'<span title="((?:mecanum_jax|identification)\.[\w.]+)">', sig)
                         if re.fullmatch(r"[A-Z][A-Z0-9_]+", t.rsplit(".", 1)[-1])})
        if names:
            bad.append(f"{page}: {plain.strip().split('(')[0][:60]}: {', '.join(names)}")
    assert not bad, "private names or undocumented constants in rendered signatures:\n" + "\n".join(bad)


def test_signatures_are_short_enough_to_read(site):  # noqa: F811
    longest = max((len(html.unescape(re.sub(r"<[^>]+>", "", sig)).strip().splitlines()), page)
                  for page, sig in _signatures(site))
    assert longest[0] <= 45, longest  # ReadOptions: one line per field (29 fields)


def test_type_aliases_in_signatures_are_links(site):  # noqa: F811
    unlinked = set()
    for page, sig in _signatures(site):
        for title in re.findall(r'<span title="([^"]+)">', sig):
            if title.rsplit(".", 1)[-1] in ALIASES and title.startswith("mecanum_jax."):
                unlinked.add(f"{page}: {title}")
    assert not unlinked, sorted(unlinked)
    page = (site / "api" / "mecanum_jax.html").read_text()
    for alias in ALIASES:
        assert f'id="mecanum_jax.{alias}"' in page, alias


def test_no_sphinx_role_is_printed_on_an_api_page(site):  # noqa: F811
    for page in sorted((site / "api").glob("*.html")):
        text = html.unescape(re.sub(r"<[^>]+>", "", page.read_text()))
        left = re.findall(r":(?:func|class|meth|attr|data|mod|exc):`?\w", text) + re.findall(r"\bExample::", text)
        assert not left, f"{page.name}: {left[:5]}"


@pytest.mark.parametrize("name", MAIN)
def test_each_main_function_shows_an_example(site, name):  # noqa: F811
    # the object's entry: from its heading to the next heading of the same level or above
    for page in (site / "api").glob("*.html"):
        text = page.read_text()
        at = text.find(f'id="{name}"')
        if at >= 0:
            break
    else:
        pytest.fail(f"{name} is on no API page")
    level = text[at - 3: at - 1]
    end = re.compile(rf"<h[1-{level[-1]}] id=").search(text, at + 10)
    entry = text[at: end.start() if end else len(text)]
    assert re.search(r"Examples?:", entry), f"{name}: no Examples section"
    assert "<code>" in entry and "&gt;&gt;&gt;" in entry, f"{name}: the example is not rendered as code"


# ---------------------------------------------------------------------------------------------
# the examples run, and print what they show

SLOW = ("mecanum_jax.montecarlo.run_study", "identification.fit", "identification.FitResult.validate",
        "identification.calibrate", "identification.design_excitation", "identification.export.simulate_mujoco")
MUJOCO = ("identification.export.export_mjcf", "identification.export.simulate_mujoco",
          "identification.export.load_mjcf", "identification.export.settle_sink", "identification.export.mujoco_log")


def _object(name: str):
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for part in parts[i:]:
            obj = getattr(obj, part)
        return obj
    raise ImportError(name)


def _run_example(name: str, tmp_path, monkeypatch):
    import doctest

    if name in MUJOCO:
        pytest.importorskip("mujoco", reason="the sim extra is not installed")
    monkeypatch.chdir(tmp_path)  # the examples write their files here
    doc = EXAMPLES.get(name) or _object(name).__doc__  # the docstring as the site shows it
    assert doc and ">>>" in doc, f"{name}: no example"
    test = doctest.DocTestParser().get_doctest(doc, {}, name, None, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)[-4000:]


def _with_examples() -> dict[str, str]:
    """``{name: docstring}`` of the public objects (and members of public classes) with ``>>>`` examples."""
    import sys

    sys.path.insert(0, str(ROOT / "tests"))
    import _api_audit

    out, seen = {}, set()
    for name, obj in sorted(_api_audit.public_objects().items()):
        target = obj.final_target if obj.is_alias else obj
        items = [(name, target)]
        if target.is_class:
            items += [(f"{name}.{m}", o) for m, o in target.members.items()
                      if not m.startswith("_") and not o.is_alias]
        for n, o in items:
            if o.docstring is not None and ">>>" in o.docstring.value and o.path not in seen:
                seen.add(o.path)
                out[n] = o.docstring.value
    return out


EXAMPLES = _with_examples()


def test_every_main_function_has_a_running_example():
    assert set(MAIN) <= set(EXAMPLES), sorted(set(MAIN) - set(EXAMPLES))


@pytest.mark.parametrize("name", [n for n in EXAMPLES if n not in SLOW])
def test_docstring_example_runs(name, tmp_path, monkeypatch):
    """Each example runs as written (its own imports, in a fresh namespace) and prints what it shows."""
    _run_example(name, tmp_path, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW)
def test_docstring_example_runs_slow(name, tmp_path, monkeypatch):
    """The examples that fit, design or run a study (minutes); the fast ones above run the same way."""
    _run_example(name, tmp_path, monkeypatch)
