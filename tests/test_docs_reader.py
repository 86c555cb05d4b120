"""The documentation site as a reader sees it: user docs only (no issue numbers, people or team
notes), and in a real browser (Chromium, 1400 px and 390 px wide) no leftover Sphinx role in the
text, no table or code block cut off at the column's edge, every image loaded and search
returning results over http.

The browser checks run one Chromium process for all pages: ``tests/data/site_check.html``, served
beside the built site, loads each page in an iframe narrowed in turn to each width and reports what it found as
JSON (``chromium --dump-dom``). They are skipped where Chromium is absent (``.ci/run`` installs it
where it runs as root).
"""

from __future__ import annotations

import functools
import html
import http.server
import json
import pathlib
import re
import subprocess
import threading
import time

import pytest

from tests.test_docs import CHROMIUM, DOCS, ROOT, _chromium, site  # noqa: F401  (site: the fixture)

# ---------------------------------------------------------------------------------------------
# what the pages say

_INTERNAL = re.compile(r"\bissues? \d+|\bengineers?\b|\bsession\b|\bthe lead\b|\bteam\b", re.I)


def test_the_pages_are_user_docs():
    """No issue numbers, people or notes of the project's work on the pages or in the changelog."""
    found = []
    for page in [*sorted(DOCS.rglob("*.md")), ROOT / "CHANGELOG.md"]:
        for n, line in enumerate(page.read_text().splitlines(), 1):
            m = _INTERNAL.search(line)
            if m:
                found.append(f"{page.relative_to(ROOT)}:{n}: {m.group(0)!r} in {line.strip()[:100]}")
    assert not found, "\n".join(found)


def test_performance_links_the_record_instead_of_embedding_it():
    text = (DOCS / "performance.md").read_text()
    assert "benchmarks/RESULTS.md" in text
    assert "--8<--" not in text
    head = text.split("## The headline figures", 1)[1].split("\n## ", 1)[0]
    assert re.search(r"^\| what \| machine \| command \|", head, re.M)  # the tables say machine and command


def test_changelog_is_keep_a_changelog():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert "https://keepachangelog.com/en/1.1.0/" in text
    versions = re.findall(r"^## (.*)$", text, re.M)
    assert versions and versions[0] == "[Unreleased]", versions
    for v in versions[1:]:  # a release: ## [1.2.3] - 2027-01-31
        assert re.fullmatch(r"\[\d+\.\d+\.\d+\] - \d{4}-\d{2}-\d{2}", v), v
    groups = re.findall(r"^### (.*)$", text, re.M)
    assert set(groups) <= {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}, groups
    for section in re.split(r"^## .*$", text, flags=re.M)[1:]:  # each group once per version
        heads = re.findall(r"^### (.*)$", section, re.M)
        assert len(heads) == len(set(heads)), heads
    assert (DOCS / "changelog.md").read_text().strip() == '--8<-- "CHANGELOG.md"'


def test_the_drawings_are_what_their_script_draws():
    import importlib.util

    spec = importlib.util.spec_from_file_location("drawings", DOCS / "tools" / "drawings.py")
    drawings = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(drawings)
    for name, make in (("robot.svg", drawings.robot), ("pipeline.svg", drawings.pipeline)):
        text = make()
        assert (DOCS / "figures" / name).read_text() == text, f"docs/figures/{name}: run make docs-figures"
        assert len(text) < 20_000 and text.startswith("<svg") and "<title>" in text
    robot = drawings.robot()
    for label in ("front-left", "front-right", "rear-left", "rear-right", "s<tspan", "k = R + r", "x′", "y′", "β"):
        assert label in robot, label


def test_guides_show_recorded_outputs():
    """The outputs on the pages come from real runs (make docs-outputs), included, not pasted."""
    makefile = (ROOT / "Makefile").read_text()
    for name, page in (("demo.txt", "identify.md"), ("validate.txt", "validate.md"),
                       ("validate_python.txt", "validate.md")):
        assert f'--8<-- "docs/recorded/{name}"' in (DOCS / page).read_text(), (name, page)
        assert f"docs/recorded/{name}:" in makefile, name
        assert (DOCS / "recorded" / name).read_text().startswith("# recorded ")
    demo = (DOCS / "recorded" / "demo.txt").read_text()
    assert "verdict: model fits" in demo  # the shipped demo's fit
    assert "validation on 1 held-out log(s): held.mcap" in (DOCS / "recorded" / "validate.txt").read_text()
    assert re.search(r"^docs-serve:", makefile, re.M)


def test_no_escaped_bar_in_a_rendered_table(site):  # noqa: F811
    """A `\\|` inside a code span of a Markdown table stays a literal backslash."""
    found = [f"{page.relative_to(site)}: {m.group(0)}" for page in site.rglob("*.html")
             for m in re.finditer(r"<td[^>]*>(?:(?!</td>).)*?<code>[^<]*\\\|", page.read_text(), re.S)]
    assert not found, "\n".join(found)


# ---------------------------------------------------------------------------------------------
# in Chromium

READER_PAGES = ("index.html", "identify.html", "validate.html", "montecarlo.html", "model.html",
                "glossary.html", "performance.html")
# pages whose every code block and table fits the column at 1400 px (elsewhere, the front page
# included, a command's printed lines are longer than any column: they scroll in their box)
FIT_AT_1400 = ("validate.html", "model.html", "glossary.html", "performance.html")
_ROLE = re.compile(r":(func|class|meth|mod|attr|data|exc|obj|ref):`|Example::")


class _CheckHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass

    def do_GET(self):
        if self.path.startswith("/wait"):  # real time for the page's search worker (see site_check.html)
            time.sleep(0.1)
            self.send_response(200)
            self.send_header("Content-Length", "0")
            self.end_headers()
            return
        super().do_GET()


@pytest.fixture(scope="module")
def reader_server(site, tmp_path_factory):  # noqa: F811  (site: the fixture imported above)
    root = tmp_path_factory.mktemp("reader")
    (root / "site").symlink_to(site)
    (root / "check.html").write_text((ROOT / "tests" / "data" / "site_check.html").read_text())
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_CheckHandler, directory=str(root)))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}/", root
    httpd.shutdown()
    httpd.server_close()


def site_check(server: str, pages, widths=(1400, 390), search: str | None = None, tmp_path=None) -> dict:
    """What ``site_check.html`` found: ``{"pages": [{page, width, roles, cut, scrolling, images,
    broken}, ...], "search": n}``."""
    query = f"pages={','.join(pages)}&widths={','.join(map(str, widths))}" + (f"&search={search}" if search else "")
    r = subprocess.run([*_chromium(tmp_path), "--virtual-time-budget=120000", "--dump-dom",
                        f"{server}check.html?{query}"], capture_output=True, text=True, timeout=300)
    m = re.search(r"RESULT (.*?)</pre>", r.stdout, re.S)
    assert m, f"no result from the check page:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return json.loads(html.unescape(m.group(1)))


@pytest.fixture(scope="module")
def seen(reader_server, tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    return site_check(reader_server[0], READER_PAGES, search="rolling", tmp_path=tmp_path_factory.mktemp("chromium"))


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_every_page_is_checked(seen):
    assert [(r["page"], r["width"]) for r in seen["pages"]] == [(p, w) for p in READER_PAGES for w in (1400, 390)]
    assert not [r for r in seen["pages"] if "error" in r], seen


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_no_sphinx_role_in_the_rendered_text(seen):
    assert not [(r["page"], r["roles"]) for r in seen["pages"] if r["roles"]]


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_nothing_is_cut_at_the_columns_edge(seen):
    """Wider content scrolls in its own box; at 1400 px the quick start's and validate's blocks fit."""
    cut = [(r["page"], r["width"], c) for r in seen["pages"] for c in r["cut"]]
    assert not cut, "\n".join(map(str, cut))
    wide = [(r["page"], s) for r in seen["pages"] if r["width"] == 1400 and r["page"] in FIT_AT_1400
            for s in r["scrolling"]]
    assert not wide, "\n".join(map(str, wide))


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_every_image_loads(seen):
    assert not [(r["page"], r["broken"]) for r in seen["pages"] if r["broken"]]
    by_page = {r["page"]: r["images"] for r in seen["pages"]}
    assert by_page["model.html"] >= 3 and by_page["index.html"] >= 1  # the robot and the pipeline drawings


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_search_returns_results_over_http(seen):
    assert seen["search"] > 0


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium)")
def test_the_check_page_sees_what_is_wrong(reader_server, tmp_path):
    """The checks themselves: a page with a role in its text, a cut line and a missing image fails them."""
    bad = reader_server[1] / "bad"  # beside site/, not in the shared build
    bad.mkdir(exist_ok=True)
    (bad / "bad.html").write_text(
        "<html><body style='width:300px'><article><p>see :func:`fit` here</p>"
        "<div style='overflow:hidden;width:200px'><span style='white-space:pre'>" + "x" * 200 + "</span></div>"
        "<pre style='overflow:auto;width:200px'>" + "y" * 200 + "</pre>"
        "<img src='missing.png'></article></body></html>")
    r = site_check(reader_server[0], ["../bad/bad.html"], widths=(390,), tmp_path=tmp_path)["pages"][0]
    assert r["roles"] and _ROLE.search(r["roles"])
    assert any("div" in c for c in r["cut"]) and not any(c.startswith("pre") for c in r["cut"])
    assert any(s.startswith("pre") for s in r["scrolling"])
    assert r["broken"] == ["missing.png"]


# ---------------------------------------------------------------------------------------------
# the figures' text, scaled to the column

COLUMN_PX = 700  # the column at 1220-1400 px wide screens (688-868 px)


def _smallest_text_px(fig) -> float:
    """The smallest text of a matplotlib figure, in px, once the figure is scaled to the column."""
    fig.canvas.draw()
    sizes = [t.get_fontsize() for t in fig.findobj(lambda a: hasattr(a, "get_text") and hasattr(a, "get_fontsize"))
             if t.get_visible() and t.get_text().strip()]
    scale = min(1.0, COLUMN_PX / (fig.get_figwidth() * fig.dpi))
    return min(sizes) * fig.dpi / 72 * scale


def test_study_figures_are_legible_and_show_every_path(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import types

    import matplotlib.figure
    import numpy as np

    from mecanum_jax.cli._montecarlo import plot_study

    rng = np.random.default_rng(0)
    n, steps = 50, 40
    t = np.linspace(0, 10, steps)
    ref = np.stack([np.sin(t / 3), np.sin(t / 1.5) / 2, 0 * t], -1)
    paths = ref[:, None, :] + 1e-4 * rng.standard_normal((steps, n, 3))
    outcomes = ["path_deviation", "peak_torque"]
    res = types.SimpleNamespace(summary={k: {} for k in [*outcomes, "status_counts", "excluded"]},
                                robots={"status": np.zeros(200, int)} | {k: rng.random(200) for k in outcomes},
                                paths=paths, t_paths=t)
    figures = []
    real_savefig = matplotlib.figure.Figure.savefig

    def savefig(fig, *args, **kwargs):
        figures.append((fig, kwargs.get("dpi")))
        return real_savefig(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    files = plot_study(res, str(tmp_path))
    assert [pathlib.Path(f).name for f in files] == ["histograms.png", "paths.png"]
    for fig, dpi in figures:
        fig.set_dpi(dpi)  # as written
        assert _smallest_text_px(fig) >= 9, fig
    _, deviation = figures[1][0].axes
    assert len(deviation.lines) == n  # one line per robot, apart at the scale of their spread
    spread = np.ptp([line.get_ydata().max() for line in deviation.lines])
    assert spread > 0.01  # [mm]: the lines do not lie on one another


def test_ci_installs_chromium_where_it_can():
    text = (ROOT / ".ci" / "run").read_text()
    assert "set -euo pipefail" in text
    install = text.index("apt-get install -y")
    assert 'id -u)" = 0' in text[:install] and "command -v chromium" in text[:install]  # root, and absent
    assert text.index("make test") > install
