"""Reading report pages back: the tables and figures of an HTML page and of its Markdown
twin, and the check that every number shown is the one in its JSON document, at the
precision it is shown with."""
from __future__ import annotations

import ast
import html
import json
import math
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

from monofit.reporting.document import MISSING, split_key

_NUMBER = re.compile(r"^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$")
_SHOWN = re.compile(r"^[-+]?(?P<integer>\d+)(?:\.(?P<fraction>\d*))?"
                    r"(?:[eE](?P<exponent>[-+]?\d+))?$")
#: A Markdown link [text](href), its text possibly holding backslash escapes.
_LINK = re.compile(r"\[((?:\\.|[^\\\]])*)\]\([^)\s]*\)")
#: A Markdown backslash escape of ASCII punctuation.
_ESCAPE = re.compile(r"\\([!-/:-@\[-`{-~])")


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tables: list[list[list[tuple[dict, str]]]] = []
        self.names: list[str] = []
        self.images: list[str] = []
        self._cell: dict | None = None
        self._text = ""

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "table":
            self.tables.append([])
            self.names.append(attrs.get("data-table", ""))
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell, self._text = attrs, ""
        elif tag == "img":
            self.images.append(unquote(attrs["src"]))

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append((self._cell, self._text))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._text += data


def html_page(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def named_tables(path: Path) -> dict:
    """The HTML tables of a page by name (data-table), as rows of cell texts."""
    page = html_page(path)
    return {name: [[text for _, text in row] for row in table]
            for name, table in zip(page.names, page.tables)}


def markdown_tables(path: Path) -> list[list[list[str]]]:
    """Tables of a Markdown page: rows of cell texts (header row first, links as text)."""
    tables, current = [], None
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if all(set(c) <= {"-", " "} and c for c in cells):
                continue  # the separator row
            if current is None:
                current = []
                tables.append(current)
            current.append([_ESCAPE.sub(r"\1", _LINK.sub(r"\1", c)) for c in cells])
        else:
            current = None
    return tables


def markdown_images(path: Path) -> list[str]:
    return [unquote(href) for href in
            re.findall(r"!\[(?:\\.|[^\\\]])*\]\(([^)]+)\)", path.read_text(encoding="utf-8"))]


def lookup(document, key: str):
    value = document
    for part in split_key(key):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def shown_agrees(text: str, expected) -> bool:
    """Whether the displayed `text` of a value is `expected` at the precision shown: a
    bool as yes / no, None or NaN as an em dash, an int or a string as it is, a float
    within half a unit of the last digit shown (trailing zeros of an integer may be
    rounding: 123500 stands for 123456)."""
    if expected is None or (isinstance(expected, float) and math.isnan(expected)):
        return text == MISSING
    if isinstance(expected, bool):
        return text == ("yes" if expected else "no")
    if isinstance(expected, (int, str)):
        return text == str(expected)
    match = _SHOWN.match(text)
    if not match:
        return False
    exponent = int(match["exponent"] or 0)
    if match["fraction"]:
        place = exponent - len(match["fraction"])
    else:
        place = exponent + len(match["integer"]) - len(match["integer"].rstrip("0") or "0")
    half_unit = 0.5 * 10.0 ** place
    return abs(float(text) - expected) <= half_unit * (1 + 1e-9) + 1e-300


def check_numbers(page_path: Path, default_source: str, page: _Page | None = None) -> int:
    """Every number cell of an HTML page carries its key; its exact value (data-value) is
    the one in its JSON document and its text shows that value at the precision shown
    (:func:`shown_agrees`). Returns the number of numbers checked."""
    page = html_page(page_path) if page is None else page
    folder = page_path.parent
    documents: dict[str, object] = {}
    checked = 0
    for table in page.tables:
        for row in table[1:]:
            for attrs, text in row:
                if "data-key" not in attrs:
                    assert not _NUMBER.match(text.strip()), \
                        f"{page_path}: number {text!r} without a source key"
                    continue
                source = attrs.get("data-source") or default_source
                if source not in documents:
                    documents[source] = json.loads((folder / source).read_text("utf-8"))
                expected = lookup(documents[source], attrs["data-key"])
                shown = ast.literal_eval(attrs["data-value"])
                if isinstance(expected, float) and isinstance(shown, float):
                    assert shown == expected or (math.isnan(shown) and math.isnan(expected)), \
                        f"{page_path}: {attrs['data-key']} = {shown!r}, not {expected!r}"
                else:
                    assert shown == expected and type(shown) is type(expected), \
                        f"{page_path}: {attrs['data-key']} = {shown!r}, not {expected!r}"
                assert shown_agrees(text, expected), \
                    f"{page_path}: {attrs['data-key']} shown as {text!r}, not {expected!r}"
                checked += 1
    return checked


def check_page(page_path: Path, default_source: str, figures: bool = True) -> int:
    """Check a page: figures exist (HTML and Markdown; with `figures`), every number cell
    agrees with its JSON document (:func:`check_numbers`), and the Markdown tables say
    what the HTML ones say. Returns the number of numbers checked."""
    page = html_page(page_path)
    folder = page_path.parent
    if figures:
        assert page.images, f"{page_path}: no figure"
        for source in page.images + markdown_images(folder / "README.md"):
            figure = folder / source
            assert figure.is_file(), f"{page_path}: figure {source} is missing"
            assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{figure} is not a PNG"
    checked = check_numbers(page_path, default_source, page)
    html_texts = [[[text for _, text in row] for row in table] for table in page.tables]
    assert markdown_tables(folder / "README.md") == html_texts, \
        f"{page_path}: the Markdown tables differ from the HTML ones"
    return checked


# --------------------------------------------------------------------------- in a browser

#: Measures, once the page and its figures have loaded, every table, figure, image and
#: preformatted block against the viewport, and writes the result into the page.
_LAYOUT_SCRIPT = """<script>
window.addEventListener("load", function () {
  var width = document.documentElement.clientWidth;
  var out = {width: width, scroll_width: document.documentElement.scrollWidth,
             overflowing: [], broken_images: [], measured: 0};
  document.querySelectorAll("table, figure, img, pre").forEach(function (element) {
    var box = element.getBoundingClientRect();
    out.measured += 1;
    if (box.left < -0.5 || box.right > width + 0.5) {
      out.overflowing.push({tag: element.tagName.toLowerCase(),
                            name: element.getAttribute("data-table")
                                  || element.getAttribute("src") || "",
                            left: box.left, right: box.right});
    }
    if (element.tagName === "IMG" && !(element.complete && element.naturalWidth > 0)) {
      out.broken_images.push(element.getAttribute("src"));
    }
  });
  var report = document.createElement("pre");
  report.id = "monofit-layout";
  report.textContent = JSON.stringify(out);
  document.body.appendChild(report);
});
</script>"""
_LAYOUT_RESULT = re.compile(r'<pre id="monofit-layout">(.*?)</pre>', re.DOTALL)
#: Flags of a headless Chromium on a machine without network or display.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run")


def chromium() -> str | None:
    """The Chromium (or Chrome) executable on the PATH, if any."""
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome", "headless_shell"):
        path = shutil.which(name)
        if path:
            return path
    return None


def run_chromium(arguments: list[str], work: Path, timeout: float = 90.0):
    """Run headless Chromium with a fresh profile under `work`; returns the
    CompletedProcess (text output)."""
    profile = tempfile.mkdtemp(prefix="chromium-profile-", dir=work)
    return subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                           *arguments], capture_output=True, text=True, timeout=timeout,
                          check=False)


def measure_layout(page: Path, work: Path, width: int = 1280, height: int = 2000) -> dict:
    """Lay `page` out in headless Chromium in a `width` x `height` window and measure it.

    A copy of the page with a measuring script (and a ``<base>`` pointing at the page's
    folder, so that its figures load) is written under `work`; Chromium dumps the DOM
    once the page has loaded.

    Returns
    -------
    dict
        ``width`` (of the viewport without scroll bar, px), ``scroll_width`` (of the
        page), ``overflowing`` (each table, figure, image or pre block reaching beyond the
        viewport: tag, name, left and right edge), ``broken_images`` (those that did not
        load) and ``measured`` (how many elements were measured).

    Raises
    ------
    RuntimeError
        Chromium failed or the page did not report its layout.
    """
    text = page.read_text(encoding="utf-8")
    base = f'<base href="{page.resolve().parent.as_uri()}/">'
    text = text.replace("<head>", "<head>" + base, 1).replace("</body>", _LAYOUT_SCRIPT
                                                              + "</body>", 1)
    folder = Path(tempfile.mkdtemp(prefix="layout-", dir=work))
    copy = folder / page.name
    copy.write_text(text, encoding="utf-8")
    done = run_chromium([f"--window-size={width},{height}", "--virtual-time-budget=10000",
                         "--dump-dom", copy.as_uri()], work)
    match = _LAYOUT_RESULT.search(done.stdout)
    if done.returncode != 0 or match is None:
        raise RuntimeError(f"{page}: Chromium exited {done.returncode} without the layout: "
                           f"{done.stderr[-2000:]}")
    return json.loads(html.unescape(match.group(1)))


#: In a frame, the measuring script's result also goes to the parent page, tagged with the
#: frame's index (its URL's fragment).
_POST_SCRIPT = """<script>
window.addEventListener("load", function () {
  var report = document.getElementById("monofit-layout");
  if (window.parent !== window && report) {
    window.parent.postMessage({index: Number(location.hash.slice(1)),
                               layout: JSON.parse(report.textContent)}, "*");
  }
});
</script>"""
#: The page of frames: collects every frame's layout, then writes them in frame order.
_FRAMES_SCRIPT = """<script>
var layouts = [], received = 0, expected = %d;
window.addEventListener("message", function (event) {
  layouts[event.data.index] = event.data.layout;
  received += 1;
  if (received === expected) {
    var report = document.createElement("pre");
    report.id = "monofit-layouts";
    report.textContent = JSON.stringify(layouts);
    document.body.appendChild(report);
  }
});
</script>"""
_LAYOUTS_RESULT = re.compile(r'<pre id="monofit-layouts">(.*?)</pre>', re.DOTALL)


def measure_layouts(pages: list[Path], work: Path, width: int = 1280,
                    height: int = 2000) -> list[dict]:
    """:func:`measure_layout` of several pages in one Chromium: each page in its own
    `width` x `height` frame (border 0) of one page, the frame being the page's viewport as
    the window is in :func:`measure_layout` (its width, scroll bar, media queries): the two
    gave the same measurements on all 14 committed pages (Chromium 156), and a page that
    fails the check measures the same in both (asserted in tests/reporting/test_report.py).
    One browser start instead of one a page.

    Returns
    -------
    list of dict
        The layouts, in the order of `pages` (the keys of :func:`measure_layout`).

    Raises
    ------
    RuntimeError
        Chromium failed or a frame did not report its layout.
    """
    folder = Path(tempfile.mkdtemp(prefix="layouts-", dir=work))
    frames = []
    for index, page in enumerate(pages):
        text = page.read_text(encoding="utf-8")
        base = f'<base href="{page.resolve().parent.as_uri()}/">'
        text = text.replace("<head>", "<head>" + base, 1).replace(
            "</body>", _LAYOUT_SCRIPT + _POST_SCRIPT + "</body>", 1)
        copy = folder / f"{index}-{page.name}"
        copy.write_text(text, encoding="utf-8")
        frames.append(f'<iframe src="{copy.as_uri()}#{index}" width="{width}" '
                      f'height="{height}" style="border: 0; display: block"></iframe>')
    outer = folder / "frames.html"
    outer.write_text("<!DOCTYPE html><html><head>" + _FRAMES_SCRIPT % len(pages)
                     + "</head><body style=\"margin: 0\">" + "".join(frames)
                     + "</body></html>", encoding="utf-8")
    done = run_chromium([f"--window-size={width + 100},{height}",
                         "--virtual-time-budget=10000", "--dump-dom", outer.as_uri()], work)
    match = _LAYOUTS_RESULT.search(done.stdout)
    if done.returncode != 0 or match is None:
        raise RuntimeError(f"{len(pages)} pages: Chromium exited {done.returncode} without "
                           f"every frame's layout: {done.stderr[-2000:]}")
    return json.loads(html.unescape(match.group(1)))
