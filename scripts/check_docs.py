"""Check the built documentation site: no broken internal link or anchor, no script, stylesheet
or font from another host (the site works offline), and in a real headless browser (Debian's
chromium): the API page renders (with a screenshot to look at), every formula is typeset by the
site's own MathJax (no raw TeX left), and the migration guide's tables show all their columns at a
1280 px wide window.

Run after ``python -m sphinx -W -b html docs docs/_build/html``::

    python scripts/check_docs.py docs/_build/html [--browser chromium] [--screenshot FILE]

Exit code 1 lists every broken link, external asset, unrendered formula or hidden table cell; 2
when the browser is missing or a page did not render.
"""

from __future__ import annotations

import argparse
import html
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

#: What the rendered API page must show: the models' documented names (autodoc ran) and a
#: numpydoc section (numpydoc ran).
API_PAGE = "api/models.html"
API_MUST_SHOW = ("dmpkit.CartesianDMP", "rollout_batch", "Parameters", "fit_pqs")
#: Pages whose formulas must be typeset: every page with math markup is found and checked; these
#: must be among them (so that a build that stopped producing math, e.g. without MyST's
#: dollarmath, cannot pass by having nothing to check).
MATH_PAGES = ("concepts.html",)
#: Pages checked for raw TeX in their rendered text even when they hold no math markup (the math
#: page writes its formulas in Unicode; the API page is the docstrings').
TEX_FREE_PAGES = ("math.html", API_PAGE)
#: TeX delimiters that must not be left in a page's rendered text (outside code).
RAW_TEX = ("\\(", "\\)", "\\[", "\\]", "$$")
#: The migration guide, rendered at a laptop's width: every table must fit its column and these
#: caveats (from the tables' last columns) must be on screen, not clipped or scrolled away.
MIGRATION_PAGE = "migration.html"
MIGRATION_WINDOW = (1280, 800)
MIGRATION_CAVEATS = (
    "D comes from the demonstration",
    "mp solves least squares; dmpkit",
    "mp integrates with RK4 by default, dmpkit with forward Euler",
    "the compiled runner does not allocate per step",
    "goals are at rest",
    "is a speed, dmpkit",
    "slows the phase by the robot",
)
#: Browser time limit (s); a cold chromium start here takes 2-5 s.
BROWSER_TIMEOUT = 120
#: Virtual time (ms) a probed page gets to load and typeset before its DOM is read.
VIRTUAL_TIME_MS = 30_000

#: Rendered in the page after it loaded (and MathJax typeset it): writes what it measured as JSON
#: into ``<pre id="dmpkit-probe">``, which ``--dump-dom`` returns.
PROBE_JS = r"""
(function () {
  var needles = window.__dmpkitNeedles || [];
  function shown(el) {
    for (; el && el.nodeType === 1; el = el.parentElement) {
      var st = getComputedStyle(el);
      if (st.display === "none" || st.visibility === "hidden") return false;
    }
    return true;
  }
  function clipOf(el) {  // the nearest ancestor that clips or scrolls horizontally
    for (el = el.parentElement; el && el !== document.body; el = el.parentElement) {
      var ox = getComputedStyle(el).overflowX;
      if (ox !== "visible") return el.getBoundingClientRect();
    }
    return null;
  }
  function textNodes(root) {
    var out = [], w = document.createTreeWalker(root, NodeFilter.SHOW_TEXT), n;
    while ((n = w.nextNode())) out.push(n);
    return out;
  }
  function measure() {
    var r = {viewport: [window.innerWidth, window.innerHeight]};
    r.mathjax = !!(window.MathJax && window.MathJax.startup && window.MathJax.version);
    r.mathjax_version = r.mathjax ? String(window.MathJax.version) : null;
    r.math_nodes = document.querySelectorAll("span.math, div.math").length;
    r.mjx = document.querySelectorAll("mjx-container").length;
    r.merror = document.querySelectorAll("mjx-merror").length;
    // the rendered text outside code, scripts and typeset formulas
    var parts = [];
    textNodes(document.body).forEach(function (n) {
      var p = n.parentElement;
      if (!p || p.closest("pre, code, script, style, textarea, mjx-container")) return;
      if (p.getClientRects().length === 0 || !shown(p)) return;
      parts.push(n.nodeValue);
    });
    r.text = parts.join("");
    // every table: does it fit its wrapper (nothing scrolled sideways out of view)?
    r.tables = Array.prototype.map.call(
      document.querySelectorAll("article table"), function (t) {
        var w = t.parentElement, wr = w.getBoundingClientRect(), tr = t.getBoundingClientRect();
        var head = t.querySelector("th, td");
        return {head: head ? head.innerText.trim().slice(0, 60) : "",
                table_right: tr.right, wrapper_right: wr.right,
                scroll: w.scrollWidth, client: w.clientWidth};
      });
    // each needle: found in one text node, displayed, and inside the window and its clip box
    r.needles = needles.map(function (s) {
      var res = {needle: s, found: false, visible: false, why: "not in the page's text"};
      var nodes = textNodes(document.querySelector("article") || document.body);
      for (var i = 0; i < nodes.length; i++) {
        var k = nodes[i].nodeValue.indexOf(s);
        if (k < 0) continue;
        res.found = true;
        var rg = document.createRange();
        rg.setStart(nodes[i], k);
        rg.setEnd(nodes[i], k + s.length);
        var rects = Array.prototype.slice.call(rg.getClientRects());
        var clip = clipOf(nodes[i].parentElement);
        var el = nodes[i].parentElement;
        if (!rects.length || !shown(el)) { res.why = "not displayed"; continue; }
        var bad = rects.filter(function (q) {
          return q.width <= 0 || q.left < 0 || q.right > window.innerWidth + 0.5 ||
            (clip && (q.left < clip.left - 0.5 || q.right > clip.right + 0.5));
        });
        if (bad.length) {
          res.why = "clipped: text spans x = " + Math.round(bad[0].left) + ".." +
            Math.round(bad[0].right) + " px, visible box " +
            (clip ? Math.round(clip.left) + ".." + Math.round(clip.right) : "0.." +
             window.innerWidth) + " px";
          continue;
        }
        res.visible = true;
        res.why = "";
        break;
      }
      return res;
    });
    return r;
  }
  function done(r) {
    var pre = document.createElement("pre");
    pre.id = "dmpkit-probe";
    pre.textContent = JSON.stringify(r);
    document.body.appendChild(pre);
  }
  window.addEventListener("load", function () {
    var mj = window.MathJax && window.MathJax.startup && window.MathJax.startup.promise;
    var fonts = document.fonts ? document.fonts.ready : null;
    Promise.all([mj || null, fonts]).then(
      function () { done(measure()); },
      function (e) { var r = measure(); r.error = String(e); done(r); });
  });
})();
"""


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(str(a["id"]))
        if tag == "a" and a.get("name"):
            self.ids.add(str(a["name"]))
        for key in ("href", "src"):
            if a.get(key) and not (tag == "link" and a.get("rel") in ("preconnect",)):
                self.links.append(str(a[key]))


def _parse(path: Path) -> _Links:
    p = _Links()
    p.feed(path.read_text(encoding="utf-8", errors="replace"))
    return p


def broken_links(site: Path) -> list[str]:
    """Every internal link (href or src) of every page whose file or anchor does not exist."""
    pages = {p.resolve(): _parse(p) for p in site.rglob("*.html")}
    bad = []
    for page, parsed in pages.items():
        for link in parsed.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue  # external: the build machine is offline, they are not followed
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if target.is_dir():
                target = target / "index.html"
            if not target.exists():
                bad.append(f"{page.relative_to(site.resolve())}: {link} (no such file)")
                continue
            if parts.fragment and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if unquote(parts.fragment) not in ids:
                    bad.append(f"{page.relative_to(site.resolve())}: {link} (no such anchor)")
    return bad


def _external(url: str | None) -> bool:
    """Whether ``url`` is fetched from another host (``//host/...`` included)."""
    return bool(url) and bool(re.match(r"\s*(https?:)?//", str(url), re.IGNORECASE))


#: ``url(...)`` or ``@import "..."`` of another host in CSS (``data:`` URIs never match).
_CSS_EXTERNAL = re.compile(
    r"""(?:url\(\s*['"]?|@import\s+['"])\s*((?:https?:)?//[^'")\s]+)""", re.IGNORECASE
)
#: ``<link rel=...>`` relations that only name a page, never load it.
_LINK_NAMING = frozenset(
    "canonical alternate author license help index search next prev previous first last".split()
)


class _Assets(HTMLParser):
    """The page's assets (scripts, stylesheets, fonts, images, frames) loaded from other hosts."""

    def __init__(self) -> None:
        super().__init__()
        self.external: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        for key in ("src", "srcset", "data", "poster"):
            if _external(a.get(key)) and tag != "a":
                self.external.append(f"<{tag} {key}={a[key]}>")
        if tag == "link" and _external(a.get("href")):
            rels = set((a.get("rel") or "").lower().split())
            if not rels or rels - _LINK_NAMING:
                self.external.append(f"<link rel={a.get('rel')} href={a['href']}>")
        style = a.get("style") or ""
        self.external += [f"<{tag} style=url({u})>" for u in _CSS_EXTERNAL.findall(style)]
        self._in_style = tag == "style"

    def handle_endtag(self, tag: str) -> None:
        self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.external += [f"<style> {u}" for u in _CSS_EXTERNAL.findall(data)]


def external_assets(site: Path) -> list[str]:
    """Every script, stylesheet, font, image or frame a page or stylesheet loads from another
    host: the site must work offline (a plain hyperlink ``<a href>`` is fine)."""
    bad = []
    for page in sorted(site.rglob("*.html")):
        p = _Assets()
        p.feed(page.read_text(encoding="utf-8", errors="replace"))
        bad += [f"{page.relative_to(site)}: {e}" for e in p.external]
    for css in sorted(site.rglob("*.css")):
        text = css.read_text(encoding="utf-8", errors="replace")
        bad += [f"{css.relative_to(site)}: {u}" for u in _CSS_EXTERNAL.findall(text)]
    return bad


def _chromium(browser: str, profile: str, *args: str) -> list[str]:
    """A headless chromium command line that cannot reach any other host: a page that needs the
    internet (a CDN) fails here even on a machine that has it."""
    return [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--host-resolver-rules=MAP * ~NOTFOUND",
        f"--user-data-dir={profile}",
        *args,
    ]


def render(site: Path, browser: str, screenshot: Path) -> str:
    """The API page's DOM after chromium rendered it, and its screenshot written."""
    url = (site / API_PAGE).resolve().as_uri()
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            _chromium(
                browser, profile, f"--screenshot={screenshot}", "--window-size=1280,1000", url
            ),
            check=True,
            capture_output=True,
            timeout=BROWSER_TIMEOUT,
        )
        dom = subprocess.run(
            _chromium(browser, profile, "--dump-dom", url),
            check=True,
            capture_output=True,
            text=True,
            timeout=BROWSER_TIMEOUT,
        ).stdout
    return dom


def _scratch_copy(site: Path, dest: Path) -> None:
    """``site`` copied to ``dest`` (hard links where the file system allows): the probes add
    their own pages there, never to the built site."""
    try:
        shutil.copytree(site, dest, copy_function=os.link)
    except OSError:
        shutil.rmtree(dest, ignore_errors=True)
        shutil.copytree(site, dest)


def probe(
    scratch: Path,
    browser: str,
    page: str,
    window: tuple[int, int] = (1280, 1000),
    needles: tuple[str, ...] = (),
) -> dict:
    """Render ``page`` of the scratch copy in chromium and return what :data:`PROBE_JS` measured
    there after the page loaded and MathJax (if the page has it) typeset it."""
    src = scratch / page
    probe_page = src.with_name(src.stem + ".dmpkit-probe.html")
    text = src.read_text(encoding="utf-8")
    inject = (
        f"<script>window.__dmpkitNeedles = {json.dumps(list(needles))};</script>"
        f"<script>{PROBE_JS}</script>"
    )
    at = text.rfind("</body>")
    probe_page.write_text(text[:at] + inject + text[at:] if at >= 0 else text + inject, "utf-8")
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            _chromium(
                browser,
                profile,
                f"--window-size={window[0]},{window[1]}",
                f"--virtual-time-budget={VIRTUAL_TIME_MS}",
                "--run-all-compositor-stages-before-draw",
                "--dump-dom",
                probe_page.as_uri(),
            ),
            check=True,
            capture_output=True,
            text=True,
            timeout=BROWSER_TIMEOUT,
        ).stdout
    m = re.search(r'<pre id="dmpkit-probe">(.*?)</pre>', dom, re.DOTALL)
    if m is None:
        raise RuntimeError(f"{page}: the page did not finish loading in the browser")
    return json.loads(html.unescape(m.group(1)))


def math_problems(site: Path, scratch: Path, browser: str) -> tuple[list[str], list[str]]:
    """Problems of the typeset formulas, and a line per page checked."""
    with_math = sorted(
        p.relative_to(site).as_posix()
        for p in site.rglob("*.html")
        if 'class="math notranslate' in p.read_text(encoding="utf-8", errors="replace")
    )
    bad = [f"{page}: no math markup (expected formulas)" for page in MATH_PAGES]
    bad = [b for b, page in zip(bad, MATH_PAGES) if page not in with_math]
    checked = []
    for page in sorted(set(with_math) | set(TEX_FREE_PAGES)):
        r = probe(scratch, browser, page)
        raw = [d for d in RAW_TEX if d in r["text"]]
        if raw:
            k = min(r["text"].find(d) for d in raw)
            context = " ".join(r["text"][max(0, k - 40) : k + 60].split())
            bad.append(f"{page}: raw TeX {' '.join(raw)} in the rendered text: ...{context}...")
        if page in with_math:
            if not r["mathjax"]:
                bad.append(f"{page}: MathJax did not load (its script is missing or external)")
            if r["mjx"] < r["math_nodes"]:
                bad.append(
                    f"{page}: {r['mjx']} typeset formulas (mjx-container) for "
                    f"{r['math_nodes']} math elements"
                )
            if r["merror"]:
                bad.append(f"{page}: {r['merror']} formulas MathJax could not parse")
            checked.append(f"{page} ({r['mjx']} formulas, MathJax {r['mathjax_version']})")
        else:
            checked.append(f"{page} (no math)")
    return bad, checked


def table_problems(scratch: Path, browser: str) -> list[str]:
    """Tables of the migration guide that do not fit a 1280 px window, and caveats off screen."""
    r = probe(scratch, browser, MIGRATION_PAGE, MIGRATION_WINDOW, MIGRATION_CAVEATS)
    bad = []
    if r["viewport"][0] != MIGRATION_WINDOW[0]:
        bad.append(f"{MIGRATION_PAGE}: the window was {r['viewport'][0]} px wide")
    for t in r["tables"]:
        if t["scroll"] > t["client"] + 1 or t["table_right"] > t["wrapper_right"] + 1:
            bad.append(
                f"{MIGRATION_PAGE}: the table '{t['head']}' is {t['scroll']} px wide in a "
                f"{t['client']} px column: its last columns are scrolled out of view"
            )
    for n in r["needles"]:
        if not n["visible"]:
            bad.append(f"{MIGRATION_PAGE}: caveat {n['needle']!r} not visible ({n['why']})")
    return bad


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").partition("\n")[0])
    parser.add_argument("site", type=Path, help="the built HTML folder")
    parser.add_argument("--browser", default="chromium", help="a chromium-compatible browser")
    parser.add_argument("--screenshot", type=Path, help="where to write the API page's PNG")
    args = parser.parse_args()
    site: Path = args.site
    if not (site / "index.html").exists():
        print(f"error: {site} has no index.html: build the site first", file=sys.stderr)
        return 2
    failed = False  # every check runs, and all that fail are listed
    bad = broken_links(site)
    n_pages = sum(1 for _ in site.rglob("*.html"))
    if bad:
        print(f"{len(bad)} broken internal links in {n_pages} pages:", *bad, sep="\n  ")
        failed = True
    else:
        print(f"links: {n_pages} pages, no broken internal link or anchor")
    bad = external_assets(site)
    if bad:
        print(f"{len(bad)} scripts, stylesheets or fonts from other hosts:", *bad, sep="\n  ")
        failed = True
    else:
        print("assets: no script, stylesheet, font or image from another host")
    browser = shutil.which(args.browser)
    if browser is None:
        print(f"error: no browser {args.browser!r} on PATH (apt-get install chromium)")
        return 2
    shot = args.screenshot or site / "_screenshot_api.png"
    dom = render(site, browser, shot)
    missing = [s for s in API_MUST_SHOW if s not in dom]
    size = shot.stat().st_size if shot.exists() else 0
    if missing or size < 10_000:
        print(f"error: {API_PAGE} did not render: missing {missing}, screenshot {size} bytes")
        return 2
    print(f"browser: {API_PAGE} rendered ({len(dom)} characters of DOM), screenshot {shot}")
    with tempfile.TemporaryDirectory(prefix=".check_docs_", dir=site.resolve().parent) as tmp:
        scratch = Path(tmp) / "site"
        _scratch_copy(site.resolve(), scratch)
        try:
            math_bad, checked = math_problems(site, scratch, browser)
            table_bad = table_problems(scratch, browser)
        except (RuntimeError, subprocess.SubprocessError) as exc:
            print(f"error: the browser did not render a page: {exc}")
            return 2
    if math_bad:
        print(f"{len(math_bad)} formula problems:", *math_bad, sep="\n  ")
    else:
        print("math: " + "; ".join(checked) + "; no raw TeX left")
    if table_bad:
        print(f"{len(table_bad)} problems of the migration guide's tables:", *table_bad, sep="\n  ")
    else:
        print(
            f"tables: {MIGRATION_PAGE} at {MIGRATION_WINDOW[0]}x{MIGRATION_WINDOW[1]}: every "
            f"table fits, {len(MIGRATION_CAVEATS)} caveats visible"
        )
    return 1 if failed or math_bad or table_bad else 0


if __name__ == "__main__":
    sys.exit(main())
