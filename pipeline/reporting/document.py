"""A report as a list of blocks, rendered to Markdown and to HTML with the same content.

Blocks are headings, paragraphs, preformatted text, tables and figures. A table cell is
text, a :class:`Link` or a :class:`Number`; a number knows where it comes from (``key``, a dotted path into
the JSON document it was read from, and ``source``, that document's path relative to the
page), so that the HTML carries ``data-key``, ``data-source`` and the exact value
(``data-value``, Python's shortest round-trip repr) beside the displayed text, and a test
can check every number of a page against its ``result.json``.

Numbers are displayed by :func:`format_value`: integers (and text values, such as version
strings) as they are, floats with six significant digits, booleans as yes / no, missing
values (None, NaN) as an em dash.

Nothing here writes a file: :func:`to_markdown` and :func:`to_html` return strings.
"""
from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import PurePosixPath as Path

__all__ = [
    "Figure",
    "Heading",
    "Link",
    "Number",
    "Paragraph",
    "Preformatted",
    "Table",
    "dotted",
    "format_value",
    "split_key",
    "to_html",
    "to_markdown",
]

MISSING = "\u2014"  # em dash


def format_value(value) -> str:
    """The displayed text of a number (module docstring)."""
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, str)):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return MISSING
    return f"{value:.6g}"


@dataclass(frozen=True)
class Number:
    """A table cell holding a number read from a JSON document.

    Attributes
    ----------
    value : float, int, bool or None
    key : str
        Dotted path of the value in its document (``parameters.K_N_N_per_m.median``); a
        component that contains a dot is bracketed (``parameters.K_N_N_per_m.[q02.5]``,
        see :func:`dotted` and :func:`split_key`).
    source : str
        The document, relative to the page (``fit/result.json``); empty: the page's own.
    """

    value: object
    key: str = ""
    source: str = ""

    @property
    def text(self) -> str:
        return format_value(self.value)


def split_key(key: str) -> list[str]:
    """The components of a dotted key; ``[...]`` protects dots (``a.[q02.5]``)."""
    parts, current, depth = [], "", 0
    for char in key:
        if char == "[":
            depth += 1
        elif char == "]":
            depth -= 1
        elif char == "." and depth == 0:
            parts.append(current)
            current = ""
            continue
        else:
            current += char
    parts.append(current)
    return parts


def dotted(*parts: str) -> str:
    """A dotted key from components, bracketing those that contain a dot."""
    return ".".join(f"[{part}]" if "." in part else part for part in parts)


@dataclass(frozen=True)
class Link:
    """A table cell or paragraph part linking to another page (relative `href`)."""

    text: str
    href: str


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """Plain text (no markup); blank lines separate paragraphs."""

    text: str


@dataclass(frozen=True)
class Preformatted:
    text: str


@dataclass(frozen=True)
class Table:
    """A table: a header row and rows of cells (str or :class:`Number`).

    Attributes
    ----------
    columns : sequence of str
    rows : sequence of sequence of (str or Number)
    caption : str
    name : str
        Identifies the table (HTML ``data-table``; Markdown: a comment line before it).
    """

    columns: Sequence[str]
    rows: Sequence[Sequence[object]]
    caption: str = ""
    name: str = ""

    def __post_init__(self) -> None:
        for row in self.rows:
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.name!r}: a row has {len(row)} cells for "
                    f"{len(self.columns)} columns"
                )


@dataclass(frozen=True)
class Figure:
    """A figure file beside the page (relative path) and its caption."""

    path: str
    caption: str
    alt: str = field(default="")


def _cell_text(cell) -> str:
    if isinstance(cell, Link):
        return f"[{cell.text}]({cell.href})"
    return cell.text if isinstance(cell, Number) else str(cell)


# --------------------------------------------------------------------------- Markdown


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def to_markdown(title: str, blocks: Sequence[object]) -> str:
    """The page as Markdown (GitHub flavour)."""
    out = [f"# {title}", ""]
    for block in blocks:
        if isinstance(block, Heading):
            out += ["#" * block.level + " " + block.text, ""]
        elif isinstance(block, Paragraph):
            out += [block.text, ""]
        elif isinstance(block, Preformatted):
            out += ["```text", block.text.rstrip("\n"), "```", ""]
        elif isinstance(block, Figure):
            out += [f"![{block.alt or Path(block.path).stem}]({block.path})", "",
                    f"*{block.caption}*", ""]
        elif isinstance(block, Table):
            if block.name:
                out.append(f"<!-- table: {block.name} -->")
            out.append("| " + " | ".join(_md_escape(c) for c in block.columns) + " |")
            out.append("|" + "|".join(" --- " for _ in block.columns) + "|")
            for row in block.rows:
                out.append("| " + " | ".join(_md_escape(_cell_text(c)) for c in row) + " |")
            out.append("")
            if block.caption:
                out += [f"*{block.caption}*", ""]
        else:  # pragma: no cover - programming error
            raise TypeError(f"not a block: {block!r}")
    return "\n".join(out).rstrip("\n") + "\n"


# --------------------------------------------------------------------------- HTML

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.2em; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.55em; text-align: right; }
th { background: #eee; }
td:first-child, th:first-child { text-align: left; }
figure { margin: 1em 0 1.5em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption, .caption { font-style: italic; color: #444; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
"""


def _html_cell(cell, tag: str = "td") -> str:
    if isinstance(cell, Number):
        attributes = f' data-value="{html.escape(repr(cell.value))}"'
        if cell.key:
            attributes += f' data-key="{html.escape(cell.key)}"'
        if cell.source:
            attributes += f' data-source="{html.escape(cell.source)}"'
        return f"<{tag}{attributes}>{html.escape(cell.text)}</{tag}>"
    if isinstance(cell, Link):
        return f'<{tag}><a href="{html.escape(cell.href)}">{html.escape(cell.text)}</a></{tag}>'
    return f"<{tag}>{html.escape(str(cell))}</{tag}>"


def to_html(title: str, blocks: Sequence[object]) -> str:
    """The page as one HTML5 document (styles inline; figures referenced beside it)."""
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{html.escape(title)}</title>", f"<style>{_STYLE}</style>", "</head>",
           "<body>", f"<h1>{html.escape(title)}</h1>"]
    for block in blocks:
        if isinstance(block, Heading):
            level = min(max(block.level, 2), 6)
            out.append(f"<h{level}>{html.escape(block.text)}</h{level}>")
        elif isinstance(block, Paragraph):
            for part in block.text.split("\n\n"):
                out.append(f"<p>{html.escape(part)}</p>")
        elif isinstance(block, Preformatted):
            out.append(f"<pre>{html.escape(block.text)}</pre>")
        elif isinstance(block, Figure):
            out.append(f'<figure><img src="{html.escape(block.path)}" '
                       f'alt="{html.escape(block.alt or Path(block.path).stem)}">'
                       f"<figcaption>{html.escape(block.caption)}</figcaption></figure>")
        elif isinstance(block, Table):
            name = f' data-table="{html.escape(block.name)}"' if block.name else ""
            out.append(f"<table{name}>")
            out.append("<thead><tr>" + "".join(_html_cell(c, "th") for c in block.columns)
                       + "</tr></thead>")
            out.append("<tbody>")
            for row in block.rows:
                out.append("<tr>" + "".join(_html_cell(c) for c in row) + "</tr>")
            out.append("</tbody></table>")
            if block.caption:
                out.append(f'<p class="caption">{html.escape(block.caption)}</p>')
        else:  # pragma: no cover - programming error
            raise TypeError(f"not a block: {block!r}")
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"
