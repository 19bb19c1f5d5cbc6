"""A report as a list of blocks, rendered to Markdown and to HTML with the same content.

Blocks are headings, paragraphs, preformatted text, tables and figures. A table cell is
text, a :class:`Link` or a :class:`Number`; a number knows where it comes from (``key``, a
dotted path into the JSON document it was read from, and ``source``, that document's path
relative to the page), so that the HTML carries ``data-key``, ``data-source`` and the exact
value (``data-value``, Python's shortest round-trip repr) beside the displayed text, and a
test can check every number of a page against its ``result.json``.

Numbers are displayed by :func:`format_value`: integers (and text values, such as version
strings) as they are, booleans as yes / no, missing values (None, NaN) as an em dash, and
floats rounded by what is known of them:

* with an ``uncertainty``: the uncertainty to two significant digits and the value to the
  same decimal place (:func:`round_to_uncertainty`: 992.504 +- 0.837067 shows as 992.50
  and 0.84);
* with ``decimals``: to that many decimal places (a BIC difference to 0.1);
* else to ``digits`` significant digits (default :data:`DEFAULT_DIGITS`; times to three).

Magnitudes below 1e-4 or from 1e6 on are written in scientific notation (1.23e+08).

Text is escaped for each target: HTML's ``<``, ``>``, ``&`` and quotes, Markdown's inline
markup (``*``, ``_``, backticks, ``|``, brackets, ``<`` ...), so that a scene named
``<script>`` or ``a|b*c`` is shown as written on both pages. A paragraph is plain text or a
sequence of text, :class:`Code` (``monofit report``, a code span on both pages) and
:class:`Link` parts.

Nothing here writes a file: :func:`to_markdown` and :func:`to_html` return strings.
"""
from __future__ import annotations

import html
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import PurePosixPath as Path
from urllib.parse import quote

__all__ = [
    "DEFAULT_DIGITS",
    "MISSING",
    "PAGE_FORMAT",
    "Code",
    "Figure",
    "Heading",
    "Link",
    "Number",
    "Paragraph",
    "Preformatted",
    "Table",
    "dotted",
    "format_decimals",
    "format_significant",
    "format_value",
    "markdown_escape",
    "round_to_uncertainty",
    "split_key",
    "to_html",
    "to_markdown",
    "uncertainty_place",
]

MISSING = "\u2014"  # em dash
#: The version of the page layout, in every HTML page (``<meta name="monofit-page">``):
#: 2 is the first that rounds numbers by their uncertainty and fits a 1280 px window.
PAGE_FORMAT = 2
#: Significant digits of a float shown without an uncertainty or a decimal place.
DEFAULT_DIGITS = 4
#: Decimal exponents from which (and below which) numbers are written as 1.23e+08.
_SCIENTIFIC_FROM, _SCIENTIFIC_BELOW = 6, -4


def _exponent(value: float) -> int:
    """Decimal exponent of a finite non-zero float (floor(log10 |value|))."""
    return math.floor(math.log10(abs(value)))


def _at_place(value: float, place: int) -> str:
    """`value` rounded to the decimal place ``10**place`` (place -2: hundredths), in fixed
    notation, or in scientific notation when its magnitude asks for it."""
    magnitude = _exponent(value) if value != 0 else place
    # rounding can carry into the next decade (9.96 -> 10.0): decide the notation after it
    rounded = round(value, -place)
    if rounded != 0:
        magnitude = max(magnitude, _exponent(rounded))
    if magnitude >= _SCIENTIFIC_FROM or magnitude < _SCIENTIFIC_BELOW:
        mantissa_decimals = max(magnitude - place, 0)
        return f"{value:.{mantissa_decimals}e}"
    if place >= 0:
        text = f"{rounded:.0f}"
        return "0" if text == "-0" else text
    text = f"{value:.{-place}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def format_significant(value: float, digits: int = DEFAULT_DIGITS) -> str:
    """`value` to `digits` significant digits (0.000159283, 2 -> 0.00016)."""
    value = float(value)
    if not math.isfinite(value):
        return MISSING
    if value == 0:
        return "0"
    place = _exponent(float(f"{value:.{digits - 1}e}")) - digits + 1
    return _at_place(value, place)


def format_decimals(value: float, decimals: int) -> str:
    """`value` to `decimals` decimal places (3.57589, 1 -> 3.6)."""
    value = float(value)
    if not math.isfinite(value):
        return MISSING
    return _at_place(value, -decimals)


def uncertainty_place(uncertainty: float) -> int | None:
    """The decimal place of an uncertainty's second significant digit (0.837 -> -2), None
    when it is not a positive finite number."""
    if uncertainty is None or not math.isfinite(uncertainty) or uncertainty <= 0:
        return None
    return _exponent(float(f"{uncertainty:.1e}")) - 1


def round_to_uncertainty(value: float, uncertainty: float) -> tuple[str, str]:
    """(value, uncertainty) as shown: the uncertainty to two significant digits, the value
    to the same decimal place.

    Examples
    --------
    >>> round_to_uncertainty(992.504, 0.837067)
    ('992.50', '0.84')
    >>> round_to_uncertainty(0.0629536, 0.000159283)
    ('0.06295', '0.00016')

    Without a usable uncertainty (None, NaN, zero) the value has :data:`DEFAULT_DIGITS`
    significant digits and the uncertainty is an em dash.
    """
    place = uncertainty_place(uncertainty)
    if place is None:
        return format_value(value), MISSING
    if value is None or not math.isfinite(float(value)):
        return MISSING, format_significant(uncertainty, 2)
    return _at_place(float(value), place), format_significant(uncertainty, 2)


def format_value(value, *, uncertainty: float | None = None, decimals: int | None = None,
                 digits: int | None = None) -> str:
    """The displayed text of a number (module docstring).

    Parameters
    ----------
    value : float, int, bool, str or None
    uncertainty : float, optional
        Round a float to the second significant digit of this (:func:`round_to_uncertainty`).
    decimals : int, optional
        Else round a float to this many decimal places.
    digits : int, optional
        Else to this many significant digits (default :data:`DEFAULT_DIGITS`).
    """
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, str)):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return MISSING
    place = uncertainty_place(uncertainty) if uncertainty is not None else None
    if place is not None:
        return _at_place(value, place)
    if decimals is not None:
        return format_decimals(value, decimals)
    if digits is not None:
        return format_significant(value, digits)
    return _trimmed(format_significant(value, DEFAULT_DIGITS))


def _trimmed(text: str) -> str:
    """Trailing zeros of a decimal fraction dropped (0.01000 -> 0.01, 1.500e-07 -> 1.5e-07):
    a number without a stated precision does not claim one."""
    mantissa, e, exponent = text.partition("e")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return mantissa + e + exponent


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
    uncertainty, decimals, digits : optional
        How a float is rounded for display (:func:`format_value`).
    """

    value: object
    key: str = ""
    source: str = ""
    uncertainty: float | None = None
    decimals: int | None = None
    digits: int | None = None

    @property
    def text(self) -> str:
        return format_value(self.value, uncertainty=self.uncertainty,
                            decimals=self.decimals, digits=self.digits)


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
    """A table cell or paragraph part linking to another page (`href`: a relative path,
    not yet percent-encoded)."""

    text: str
    href: str


@dataclass(frozen=True)
class Code:
    """A paragraph part shown as code (a command, a file name): ``<code>`` in HTML, a code
    span in Markdown."""

    text: str


@dataclass(frozen=True)
class Heading:
    text: str
    level: int = 2


@dataclass(frozen=True)
class Paragraph:
    """Text without markup (every character shown as written), or a sequence of text,
    :class:`Code` and :class:`Link` parts; blank lines in the text separate paragraphs."""

    text: str | Sequence[object]

    @property
    def parts(self) -> tuple:
        return (self.text,) if isinstance(self.text, str) else tuple(self.text)


@dataclass(frozen=True)
class Preformatted:
    text: str


@dataclass(frozen=True)
class Table:
    """A table: a header row and rows of cells (str, :class:`Link` or :class:`Number`).

    Attributes
    ----------
    columns : sequence of str
    rows : sequence of sequence of (str, Link or Number)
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


def _href(path: str) -> str:
    """A relative path as a URL path: percent-encoded, ``/`` kept."""
    return quote(path, safe="/#")


def _paragraphs(parts: Sequence[object]) -> list[list[object]]:
    """Parts split into paragraphs at the blank lines of their text parts."""
    paragraphs: list[list[object]] = [[]]
    for part in parts:
        if isinstance(part, str):
            pieces = part.split("\n\n")
            for i, piece in enumerate(pieces):
                if i:
                    paragraphs.append([])
                if piece:
                    paragraphs[-1].append(piece)
        elif isinstance(part, (Code, Link)):
            paragraphs[-1].append(part)
        else:  # pragma: no cover - programming error
            raise TypeError(f"not a paragraph part: {part!r}")
    return [p for p in paragraphs if p]


# --------------------------------------------------------------------------- Markdown

#: Characters that start inline markup somewhere in GitHub-flavoured Markdown (emphasis,
#: code, links, raw HTML, entities, tables, strike-through, math, escapes).
_MD_INLINE = re.compile(r"([\\`*_\[\]<>|~&$])")
#: What makes a line a heading, quote, list item, rule or setext underline.
_MD_LINE_START = re.compile(r"^(\s*)([#+=-]|\d+(?=[.)]))")


def markdown_escape(text: str) -> str:
    """`text` as inline Markdown that shows it as written (newlines become spaces)."""
    return _MD_INLINE.sub(r"\\\1", " ".join(text.split("\n")))


def _md_line(text: str) -> str:
    """Escaped inline Markdown that starts a line: also what would make the line a
    heading, list item, quote or rule (``# x``, ``- x``, ``1. x``)."""
    match = _MD_LINE_START.match(text)
    if match:
        start = match.end() if match.group(2)[0].isdigit() else match.start(2)
        text = text[:start] + "\\" + text[start:]
    return text


def _md_code(text: str) -> str:
    longest = max((len(run) for run in re.findall(r"`+", text)), default=0)
    fence = "`" * (longest + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _md_inline(part) -> str:
    if isinstance(part, Link):
        return f"[{markdown_escape(part.text)}]({_href(part.href)})"
    if isinstance(part, Code):
        return _md_code(" ".join(part.text.split("\n")))
    if isinstance(part, Number):
        return markdown_escape(part.text)
    return markdown_escape(str(part))


def _md_fence(text: str) -> str:
    longest = max((len(run) for run in re.findall(r"`+", text)), default=0)
    return "`" * max(3, longest + 1)


def to_markdown(title: str, blocks: Sequence[object]) -> str:
    """The page as Markdown (GitHub flavour); every text is escaped (module docstring)."""
    out = [f"# {markdown_escape(title)}", ""]
    for block in blocks:
        if isinstance(block, Heading):
            out += ["#" * block.level + " " + markdown_escape(block.text), ""]
        elif isinstance(block, Paragraph):
            for paragraph in _paragraphs(block.parts):
                out += [_md_line("".join(_md_inline(part) for part in paragraph)), ""]
        elif isinstance(block, Preformatted):
            fence = _md_fence(block.text)
            out += [fence + "text", block.text.rstrip("\n"), fence, ""]
        elif isinstance(block, Figure):
            alt = markdown_escape(block.alt or Path(block.path).stem)
            out += [f"![{alt}]({_href(block.path)})", ""]
            if block.caption.strip():
                out += [f"*{markdown_escape(block.caption.strip())}*", ""]
        elif isinstance(block, Table):
            if block.name:
                out.append(f"<!-- table: {block.name.replace('--', '- -')} -->")
            out.append("| " + " | ".join(markdown_escape(c) for c in block.columns) + " |")
            out.append("|" + "|".join(" --- " for _ in block.columns) + "|")
            for row in block.rows:
                out.append("| " + " | ".join(_md_inline(c) for c in row) + " |")
            out.append("")
            if block.caption.strip():
                out += [f"*{markdown_escape(block.caption.strip())}*", ""]
        else:  # pragma: no cover - programming error
            raise TypeError(f"not a block: {block!r}")
    return "\n".join(out).rstrip("\n") + "\n"


# --------------------------------------------------------------------------- HTML

#: Page style: numbers right-aligned on one line, text left-aligned and wrapped, so that the
#: widest table (the parameters: 14 columns, nine of them numbers of up to eight significant
#: digits where peaks extracted from traces pin a work of adhesion to 1e-5) fits a 1280 px
#: window (checked in a browser by the tests).
_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 76em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.2em; font-size: 0.8em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.4em; text-align: left; }
td[data-value] { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
th { background: #eee; font-weight: 600; }
figure { margin: 1em 0 1.5em; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption, .caption { font-style: italic; color: #444; }
code { background: #f3f3f3; padding: 0 0.2em; border-radius: 3px; font-size: 0.92em;
       overflow-wrap: anywhere; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
"""


def _html_inline(part) -> str:
    if isinstance(part, Link):
        return f'<a href="{html.escape(_href(part.href))}">{html.escape(part.text)}</a>'
    if isinstance(part, Code):
        return f"<code>{html.escape(part.text)}</code>"
    return html.escape(str(part))


def _html_cell(cell, tag: str = "td") -> str:
    if isinstance(cell, Number):
        attributes = f' data-value="{html.escape(repr(cell.value))}"'
        if cell.key:
            attributes += f' data-key="{html.escape(cell.key)}"'
        if cell.source:
            attributes += f' data-source="{html.escape(cell.source)}"'
        return f"<{tag}{attributes}>{html.escape(cell.text)}</{tag}>"
    return f"<{tag}>{_html_inline(cell)}</{tag}>"


def to_html(title: str, blocks: Sequence[object]) -> str:
    """The page as one HTML5 document (styles inline; figures referenced beside it)."""
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f'<meta name="monofit-page" content="{PAGE_FORMAT}">',
           f"<title>{html.escape(title)}</title>", f"<style>{_STYLE}</style>", "</head>",
           "<body>", f"<h1>{html.escape(title)}</h1>"]
    for block in blocks:
        if isinstance(block, Heading):
            level = min(max(block.level, 2), 6)
            out.append(f"<h{level}>{html.escape(block.text)}</h{level}>")
        elif isinstance(block, Paragraph):
            for paragraph in _paragraphs(block.parts):
                out.append("<p>" + "".join(_html_inline(part) for part in paragraph) + "</p>")
        elif isinstance(block, Preformatted):
            out.append(f"<pre>{html.escape(block.text)}</pre>")
        elif isinstance(block, Figure):
            out.append(f'<figure><img src="{html.escape(_href(block.path))}" '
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
