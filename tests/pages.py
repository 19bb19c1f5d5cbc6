"""Reading report pages back: the tables and figures of an HTML page and of its Markdown
twin, and the check that every number shown is the one in its JSON document."""
from __future__ import annotations

import ast
import json
import math
import re
from html.parser import HTMLParser
from pathlib import Path

from monofit.reporting.document import format_value, split_key

_NUMBER = re.compile(r"^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$")
_LINK = re.compile(r"\[([^\]]*)\]\([^)]*\)")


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
            self.images.append(attrs["src"])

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
            cells = [c.strip().replace("\\|", "|")
                     for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            if all(set(c) <= {"-", " "} and c for c in cells):
                continue  # the separator row
            if current is None:
                current = []
                tables.append(current)
            current.append([_LINK.sub(r"\1", c) for c in cells])
        else:
            current = None
    return tables


def markdown_images(path: Path) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)]+)\)", path.read_text(encoding="utf-8"))


def lookup(document, key: str):
    value = document
    for part in split_key(key):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def check_page(page_path: Path, default_source: str) -> int:
    """Check a page: figures exist (HTML and Markdown), every number cell carries its key
    and equals the value in its JSON document, and the Markdown tables say what the HTML
    ones say. Returns the number of numbers checked."""
    page = html_page(page_path)
    folder = page_path.parent
    assert page.images, f"{page_path}: no figure"
    for source in page.images + markdown_images(folder / "README.md"):
        figure = folder / source
        assert figure.is_file(), f"{page_path}: figure {source} is missing"
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{figure} is not a PNG"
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
                assert text == format_value(expected), (page_path, attrs["data-key"], text)
                if _NUMBER.match(text):
                    assert math.isclose(float(text), float(expected), rel_tol=1e-5,
                                        abs_tol=1e-300), (page_path, attrs["data-key"])
                checked += 1
    html_texts = [[[text for _, text in row] for row in table] for table in page.tables]
    assert markdown_tables(folder / "README.md") == html_texts, \
        f"{page_path}: the Markdown tables differ from the HTML ones"
    return checked
