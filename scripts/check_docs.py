"""Check the built docs site as a reader sees it (``make docs-check``).

1. Links: every internal link (``href``) and image (``src``) of every built HTML page must point at a file of the
   site, and its ``#fragment`` at an ``id`` of that page. A cross-reference Sphinx could not resolve on a
   hand-written page (a ``{py:func}`` role of the notation table, say) counts as broken too: it renders as code
   without a link. External links (``http(s)://``, ``mailto:``) are listed, not fetched.
2. Screenshots: headless Chromium renders the index and one environment page to PNG files
   (``docs/_build/screenshots/``), to look at.

    python scripts/check_docs.py [docs/_build/html] [--no-screenshots]

Exit status: 0 when nothing is broken, 1 otherwise (each broken link on one line), 2 when Chromium is missing.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

#: the pages photographed: (page, PNG name, window size)
SCREENSHOTS = (
    ("index.html", "index.png", "1440,1400"),
    ("_generated/envs/table_carry.html", "env_table_carry.png", "1440,2600"),
)
#: Chromium's headless flags that work without a display, a GPU or a network
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
)  # fmt: skip
#: pages whose code spans may name objects outside the site (type hints of numpy, mujoco, ...): not checked
#: for unresolved cross-references
API_PREFIXES = ("_generated/api/", "_modules/")


class Page(HTMLParser):
    """The links, images, ids and unresolved cross-references of one HTML page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.links: list[str] = []
        self.images: list[str] = []
        self.ids: set[str] = set()
        self.unresolved: list[str] = []
        self._a_depth = 0
        self._xref = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a":
            self._a_depth += 1
            if "name" in a:
                self.ids.add(a["name"])
            if a.get("href"):
                self.links.append(a["href"])
        elif tag == "img" and a.get("src"):
            self.images.append(a["src"])
        elif tag == "code" and "xref" in (a.get("class") or "").split() and not self._a_depth:
            self._xref = ""
        elif tag == "link" and a.get("rel") == "stylesheet" and a.get("href"):
            self.links.append(a["href"])
        elif tag == "script" and a.get("src"):
            self.images.append(a["src"])

    def handle_data(self, data):
        if self._xref is not None:
            self._xref += data

    def handle_endtag(self, tag):
        if tag == "a":
            self._a_depth -= 1
        elif tag == "code" and self._xref is not None:
            self.unresolved.append(self._xref.strip())
            self._xref = None


def parse(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def check_links(site: Path) -> tuple[list[str], int, int, list[str]]:
    """``(broken, links checked, images checked, external links)`` over every page of ``site``."""
    site = site.resolve()
    pages = {p.resolve(): parse(p) for p in sorted(site.rglob("*.html"))}
    broken, external = [], set()
    n_links = n_images = 0
    for path, page in pages.items():
        rel = path.relative_to(site).as_posix()
        for kind, targets in (("link", page.links), ("image", page.images)):
            for url in targets:
                parts = urlsplit(url)
                if parts.scheme in ("http", "https", "mailto") or url.startswith("//"):
                    external.add(url)
                    continue
                if parts.scheme:  # data:, javascript: ...
                    continue
                n_links += kind == "link"
                n_images += kind == "image"
                target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
                if target.is_dir():
                    target = target / "index.html"
                if not target.is_file() or site not in target.parents:
                    broken.append(f"{rel}: {kind} {url} → no such file")
                    continue
                if parts.fragment and target.suffix == ".html":
                    ids = pages[target].ids if target in pages else parse(target).ids
                    if unquote(parts.fragment) not in ids:
                        broken.append(f"{rel}: {kind} {url} → no id {parts.fragment!r} in {target.name}")
        if not rel.startswith(API_PREFIXES):
            broken.extend(f"{rel}: unresolved cross-reference {name!r}" for name in page.unresolved)
    return broken, n_links, n_images, sorted(external)


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(chromium: str, page: Path, out: Path, size: str) -> None:
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", f"--window-size={size}",
               f"--screenshot={out}", page.resolve().as_uri()]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=dict(os.environ, HOME=profile))
    if proc.returncode != 0 or not out.is_file() or out.stat().st_size == 0:
        raise RuntimeError(f"chromium failed on {page}: {proc.stderr.strip()[-500:]}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python scripts/check_docs.py", description=__doc__.splitlines()[0])
    parser.add_argument("site", nargs="?", type=Path, default=Path("docs/_build/html"), help="the built HTML")
    parser.add_argument("--shots", type=Path, help="screenshot folder (default: <site>/../screenshots)")
    parser.add_argument("--no-screenshots", action="store_true", help="check the links only")
    args = parser.parse_args(argv)
    if not (args.site / "index.html").is_file():
        print(f"check_docs: no built site at {args.site} (run make docs)", file=sys.stderr)
        return 1
    broken, n_links, n_images, external = check_links(args.site)
    pages = len(list(args.site.rglob("*.html")))
    print(f"links: {pages} pages, {n_links} internal links and {n_images} images/scripts checked, "
          f"{len(broken)} broken; {len(external)} external links not fetched")  # fmt: skip
    for line in broken:
        print(f"  broken: {line}")
    if not args.no_screenshots:
        chromium = find_chromium()
        if chromium is None:
            print("check_docs: chromium is missing (bash scripts/docs-deps.sh installs it)", file=sys.stderr)
            return 2
        shots = args.shots or args.site.parent / "screenshots"
        shots.mkdir(parents=True, exist_ok=True)
        for page, name, size in SCREENSHOTS:
            screenshot(chromium, args.site / page, shots / name, size)
            print(f"screenshot: {shots / name} ({page}, {size.replace(',', '×')} px)")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
