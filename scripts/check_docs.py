"""Check the built documentation site: no broken internal link or anchor, and the API page
renders in a real headless browser (Debian's chromium), with a screenshot to look at.

Run after ``python -m sphinx -W -b html docs docs/_build/html``::

    python scripts/check_docs.py docs/_build/html [--browser chromium] [--screenshot FILE]

Exit code 1 lists every broken link; 2 when the browser is missing or the page did not render.
"""

from __future__ import annotations

import argparse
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
#: Browser time limit (s); a cold chromium start here takes 2-5 s.
BROWSER_TIMEOUT = 120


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


def render(site: Path, browser: str, screenshot: Path) -> str:
    """The API page's DOM after chromium rendered it, and its screenshot written."""
    url = (site / API_PAGE).resolve().as_uri()
    common = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    with tempfile.TemporaryDirectory() as profile:
        common.append(f"--user-data-dir={profile}")
        subprocess.run(
            [*common, f"--screenshot={screenshot}", "--window-size=1280,1000", url],
            check=True,
            capture_output=True,
            timeout=BROWSER_TIMEOUT,
        )
        dom = subprocess.run(
            [*common, "--dump-dom", url],
            check=True,
            capture_output=True,
            text=True,
            timeout=BROWSER_TIMEOUT,
        ).stdout
    return dom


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
    bad = broken_links(site)
    n_pages = sum(1 for _ in site.rglob("*.html"))
    if bad:
        print(f"{len(bad)} broken internal links in {n_pages} pages:", *bad, sep="\n  ")
        return 1
    print(f"links: {n_pages} pages, no broken internal link or anchor")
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
