"""The documentation site: it builds with --strict, works offline, serves every page and asset,
documents every public name, and every example on its pages runs.

The site is built once per test session (``mkdocs build --strict`` into a shared temporary
folder, under a file lock so that pytest-xdist workers share one build). Code blocks of
``docs/*.md``: every ```` ```python ```` and ```` ```sh ```` block runs, the fast blocks of a
page together (one process per page and language), in a scratch folder holding ``data/`` and
``examples/`` (links to the repository's). A comment on the line before a block changes that:
``<!-- docs-test: slow (why) -->`` (only with ``-m slow`` / ``make test-all``; the slow blocks of
a page and language run together, like the fast ones),
``<!-- docs-test: real-logs -->`` (slow, and only where ``../shared/real-logs`` exists),
``<!-- docs-test: skip (why) -->`` (never).
"""

from __future__ import annotations

import functools
import html.parser
import http.server
import os
import pathlib
import re
import shutil
import subprocess
import sys
import threading
import urllib.parse
import urllib.request
import zlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
BIN = pathlib.Path(sys.executable).parent
REAL_LOGS = pathlib.Path(os.environ.get("MECANUM_REAL_LOGS", ROOT.parent / "shared" / "real-logs"))
CHROMIUM = next((shutil.which(c) for c in ("chromium", "chromium-browser", "google-chrome") if shutil.which(c)), None)


# ---------------------------------------------------------------------------------------------
# the site, built once per session


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> pathlib.Path:
    """The built site's folder (``mkdocs build --strict``), shared by every xdist worker."""
    pytest.importorskip("mkdocs", reason="the docs extra is not installed (pip install -e '.[docs]')")
    from filelock import FileLock

    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent  # common to the workers of one run (and to this run only)
    out, log = shared / "docs-site", shared / "docs-site.log"
    with FileLock(str(shared / "docs-site.lock")):
        if not (out / "index.html").exists() and not log.exists():
            env = os.environ | {"NO_MKDOCS_2_WARNING": "1"}
            r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                               cwd=ROOT, capture_output=True, text=True, env=env)
            log.write_text(f"exit {r.returncode}\n{r.stdout}{r.stderr}")
    text = log.read_text()
    assert text.startswith("exit 0") and (out / "index.html").exists(), text[-4000:]
    return out


def test_site_builds_strict_without_warnings(site):
    text = (site.parent / "docs-site.log").read_text()
    assert not re.search(r"^WARNING", text, re.M), text


PAGES = ("index", "model", "logs", "identify", "calibrate", "montecarlo", "jax", "performance",
         "contributing", "cli", "changelog", "api/mecanum_jax", "api/logs", "api/montecarlo", "api/testing",
         "api/identification")


def test_every_page_is_built_and_in_the_nav(site):
    index = (site / "index.html").read_text()
    for page in PAGES:
        assert (site / f"{page}.html").is_file(), page
        assert f'href="{page}.html"' in index or page == "index", f"{page} is not in the navigation"


def test_every_page_in_docs_is_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text().split("\nnav:", 1)[1]
    listed = set(re.findall(r":\s*([\w/.-]+\.md)\s*$", nav, re.M))
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if "hooks" not in p.parts}
    assert not pages - listed, f"add these pages to nav in mkdocs.yml: {sorted(pages - listed)}"
    assert not listed - pages, f"nav names pages that do not exist: {sorted(listed - pages)}"


# ---------------------------------------------------------------------------------------------
# offline: nothing is loaded from another host

class _Loads(html.parser.HTMLParser):
    """Every URL a page loads (script, style sheet, image, font, frame, ...) or links to."""

    LOADS = {("script", "src"), ("link", "href"), ("img", "src"), ("source", "src"), ("source", "srcset"),
             ("iframe", "src"), ("embed", "src"), ("object", "data"), ("video", "src"), ("audio", "src"),
             ("video", "poster"), ("input", "src")}

    def __init__(self):
        super().__init__()
        self.loads: list[tuple[str, str]] = []
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if value is None:
                continue
            if (tag, name) in self.LOADS:
                if tag == "link" and dict(attrs).get("rel") in ("canonical", "alternate", "author"):
                    continue  # not loaded by the browser
                self.loads.append((f"<{tag} {name}>", value))
            elif name == "href":
                self.links.append(value)
            elif name == "style" and "url(" in value:
                self.loads += [("style attribute", u) for u in _css_urls(value)]


def _css_urls(css: str) -> list[str]:
    urls = re.findall(r"""url\(\s*['"]?([^'")\s]+)""", css)
    urls += re.findall(r"""@import\s+['"]([^'"]+)""", css)
    return urls


def _parse(page: pathlib.Path) -> _Loads:
    p = _Loads()
    p.feed(page.read_text(errors="replace"))
    return p


def test_site_loads_nothing_from_another_host(site):
    remote = re.compile(r"^\s*(https?:)?//", re.I)
    bad = []
    for page in site.rglob("*.html"):
        for what, url in _parse(page).loads:
            if remote.match(url):
                bad.append(f"{page.relative_to(site)}: {what} {url}")
        # inline <style> blocks
        for css in re.findall(r"<style[^>]*>(.*?)</style>", page.read_text(errors="replace"), re.S):
            bad += [f"{page.relative_to(site)}: <style> {u}" for u in _css_urls(css) if remote.match(u)]
    for sheet in site.rglob("*.css"):
        bad += [f"{sheet.relative_to(site)}: {u}" for u in _css_urls(sheet.read_text(errors="replace"))
                if remote.match(u)]
    for script in site.rglob("*.js"):  # a script that would inject a remote font or script
        text = script.read_text(errors="replace")
        fonts = re.findall(r"https?://fonts\.(?:googleapis|gstatic)\.com[^'\"]*", text)
        bad += [f"{script.relative_to(site)}: {u}" for u in fonts]
    assert not bad, "\n".join(bad)


def test_maths_is_rendered_at_build_time(site):
    page = (site / "model.html").read_text()
    assert page.count("<math") > 10
    assert "\\(" not in page and "\\[" not in page.replace("\\[HR2017]", "")  # no TeX left for a script


# ---------------------------------------------------------------------------------------------
# served on localhost: every page and every asset they link to


@pytest.fixture(scope="module")
def server(site):
    handler = functools.partial(_QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/"
    httpd.shutdown()
    httpd.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def test_every_page_and_asset_is_served(server):
    seen, todo, missing = set(), [server + "index.html", server + "search/search_index.json"], []
    while todo:
        url = todo.pop()
        if url in seen:
            continue
        seen.add(url)
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                body, kind = r.read(), r.headers.get_content_type()
        except urllib.error.HTTPError as e:
            missing.append(f"{url}: {e.code}")
            continue
        refs = []
        if kind == "text/html":
            p = _Loads()
            p.feed(body.decode(errors="replace"))
            refs = [u for _, u in p.loads] + p.links
        elif kind == "text/css":
            refs = _css_urls(body.decode(errors="replace"))
        for ref in refs:
            target = urllib.parse.urljoin(url, ref.split(" ")[0])
            target = urllib.parse.urldefrag(target).url
            if target.startswith(server) and target not in seen:
                todo.append(target)
    assert not missing, "\n".join(missing)
    for page in PAGES:  # every page is reachable by links from the front page
        assert server + f"{page}.html" in seen, page
    for figure in (DOCS / "figures").glob("*.png"):
        assert server + f"figures/{figure.name}" in seen, figure.name
    assert any(u.endswith(".css") for u in seen) and any(u.endswith(".js") for u in seen)


# ---------------------------------------------------------------------------------------------
# the API reference: every public name, with signature and docstring


def _inventory(site: pathlib.Path) -> dict[str, tuple[str, str]]:
    """``{name: (role, uri)}`` of the site's Sphinx inventory (objects.inv, version 2)."""
    data = (site / "objects.inv").read_bytes()
    header = data.split(b"\n", 4)
    assert header[0] == b"# Sphinx inventory version 2"
    out = {}
    for line in zlib.decompress(header[4]).decode().splitlines():
        m = re.match(r"(\S+)\s+(\S+)\s+-?\d+\s+(\S+)\s+(.*)", line)
        if m:
            name, role, uri = m.group(1), m.group(2), m.group(3)
            out[name] = (role, uri.replace("$", name))
    return out


def _public():
    sys.path.insert(0, str(ROOT / "tests"))
    import _api_audit

    return _api_audit


def test_every_public_name_is_in_objects_inv_with_signature_and_docstring(site):
    audit = _public()
    objects = audit.public_objects()
    assert len(objects) > 100
    inv = _inventory(site)
    pages: dict[str, str] = {}
    missing, unsigned, short = [], [], []
    for name, obj in sorted(objects.items()):
        if name not in inv:
            missing.append(name)
            continue
        role, uri = inv[name]
        path, _, anchor = uri.partition("#")
        page = pages.setdefault(path, (site / path).read_text())
        at = page.find(f'id="{anchor}"')
        assert at >= 0, f"{name}: no anchor #{anchor} on {path}"
        if role in ("py:function", "py:class", "py:method"):
            # the rendered signature follows the heading: a code block with the parameters
            if "doc-signature" not in page[at: at + 4000]:
                unsigned.append(name)
        short += [f"{name}: {p}" for p in audit.problems(obj)]
    assert not missing, "public names without an entry in objects.inv: " + ", ".join(missing)
    assert not unsigned, "entries without a rendered signature: " + ", ".join(unsigned)
    assert not short, "docstrings that fall short:\n" + "\n".join(short)


def test_internal_and_cli_are_not_in_the_api_reference(site):
    for page in (site / "api").glob("*.html"):
        ids = re.findall(r'id="(mecanum_jax\.(?:internal|cli)\b[^"]*)"', page.read_text())
        assert not ids, f"{page.name} documents {ids[:5]}"



# ---------------------------------------------------------------------------------------------
# the command-line reference is generated from the parsers


def test_cli_reference_lists_every_command_and_option(site):
    import argparse

    from mecanum_jax import cli

    page = (site / "cli.html").read_text()
    parser = cli._build_parser([])[0]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert sub.choices
    for name, p in sub.choices.items():
        assert f'id="{name}"' in page, name
        for action in p._actions:
            for flag in action.option_strings:
                assert f"<code>{flag}" in page, f"{name} {flag} missing from cli.html"


# ---------------------------------------------------------------------------------------------
# the README is the front page


def test_readme_is_a_front_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert "--8<-- [start:quick-start]" in text and "--8<-- [end:quick-start]" in text
    assert '--8<-- "README.md:quick-start"' in (DOCS / "index.md").read_text()
    for page in re.findall(r"`docs/([\w/]+\.md)`", text):
        assert (DOCS / page).exists(), page


# ---------------------------------------------------------------------------------------------
# every example of the pages runs

_FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```\s*$", re.M | re.S)
_MARK = re.compile(r"<!--\s*docs-test:\s*(slow|real-logs|skip)\b[^>]*-->\s*$")


def _blocks(page: pathlib.Path) -> list[tuple[str, str, str, int]]:
    """``(lang, tier, code, line)`` of every python / sh block of a page; tier fast|slow|real-logs|skip."""
    text = page.read_text()
    out = []
    for m in _FENCE.finditer(text):
        lang = {"python": "python", "py": "python", "sh": "sh", "bash": "sh", "shell": "sh"}.get(m.group(1))
        if lang is None:
            continue
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = _MARK.search(before)
        out.append((lang, mark.group(1) if mark else "fast", m.group(2), text[: m.start()].count("\n") + 1))
    return out


def _cases():
    cases = []
    for page in sorted(DOCS.rglob("*.md")):
        rel = page.relative_to(DOCS).as_posix()
        blocks = _blocks(page)
        for lang in ("python", "sh"):
            fast = [b for b in blocks if b[0] == lang and b[1] == "fast"]
            if fast:
                cases.append(pytest.param(rel, lang, [b[2] for b in fast], id=f"{rel}-{lang}"))
            # the slow blocks of a page and language run together too (a later one may use what
            # an earlier one made), named by the first one's line
            slow = [b for b in blocks if b[0] == lang and b[1] == "slow"]
            if slow:
                cases.append(pytest.param(rel, lang, [b[2] for b in slow], id=f"{rel}:{slow[0][3]}-{lang}",
                                          marks=[pytest.mark.slow]))
        for lang, tier, code, line in blocks:
            if tier == "real-logs":
                marks = [pytest.mark.slow, pytest.mark.skipif(
                    not REAL_LOGS.is_dir(), reason=f"needs the real robot's logs ({REAL_LOGS} is absent)")]
                cases.append(pytest.param(rel, lang, [code], id=f"{rel}:{line}-{lang}", marks=marks))
    return cases


def _scratch(tmp_path: pathlib.Path) -> pathlib.Path:
    """A working folder like a clone's root: data/, examples/, benchmarks/, and ../shared beside it."""
    work = tmp_path / "repo"
    work.mkdir()
    for name in ("data", "examples", "benchmarks", "docs"):
        (work / name).symlink_to(ROOT / name)
    (work / ".venv").symlink_to(BIN.parent)  # the whole environment, so .venv/bin/python finds its packages
    if REAL_LOGS.is_dir():
        (tmp_path / "shared").mkdir()
        (tmp_path / "shared" / "real-logs").symlink_to(REAL_LOGS)
    return work


@pytest.mark.parametrize("page, lang, codes", _cases())
def test_docs_example_runs(page, lang, codes, tmp_path):
    work = _scratch(tmp_path)
    env = os.environ | {"PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg",
                        "PYTHONPATH": str(ROOT)}
    if lang == "python":
        script = "\n\n".join(codes)
        cmd = [sys.executable, "-c", script]
    else:
        script = "set -euo pipefail\n" + "\n".join(codes)
        cmd = ["bash", "-c", script]
    r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    assert r.returncode == 0, (f"docs/{page} ({lang}) failed:\n{script}\n"
                               f"--- stdout\n{r.stdout[-3000:]}\n--- stderr\n{r.stderr[-3000:]}")


def test_every_block_is_seen_by_the_collector():
    # a fence with an unusual tag (```Python, ```console with commands) would silently escape the runner
    for page in DOCS.rglob("*.md"):
        for m in _FENCE.finditer(page.read_text()):
            assert m.group(1) in ("python", "py", "sh", "bash", "shell", "text", "yaml", "toml", "json"), \
                f"{page}: ```{m.group(1)} (use python or sh for what runs, text for output)"


# ---------------------------------------------------------------------------------------------
# rendered in a real browser


def _chromium(tmp_path):
    return [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
            "--disable-dev-shm-usage", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}"]


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
@pytest.mark.parametrize("page, expect", [("model.html", "<math"), ("api/mecanum_jax.html", "doc-signature")])
def test_page_dom_in_chromium(server, page, expect, tmp_path):
    dom = subprocess.run([*_chromium(tmp_path), "--virtual-time-budget=5000", "--dump-dom", server + page],
                         capture_output=True, text=True, timeout=180)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert expect in dom.stdout and "md-search" in dom.stdout  # the page and Material's scripts ran


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
@pytest.mark.parametrize("page", ["index.html", "api/mecanum_jax.html"])
def test_page_renders_in_chromium(server, page, tmp_path):
    shot = tmp_path / "shot.png"
    common = _chromium(tmp_path)
    r = subprocess.run([*common, "--window-size=1280,900", f"--screenshot={shot}", server + page],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and shot.is_file(), r.stderr[-2000:]
    import matplotlib.image

    img = matplotlib.image.imread(shot)
    assert img.shape[0] >= 800 and img.shape[1] >= 1200
    assert img[..., :3].std() > 0.05  # not a blank page
    keep = os.environ.get("MECANUM_DOCS_SCREENSHOTS")
    if keep:  # to look at them: MECANUM_DOCS_SCREENSHOTS=out/shots pytest tests/test_docs.py -k chromium
        pathlib.Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, pathlib.Path(keep) / page.replace("/", "_").replace(".html", ".png"))
