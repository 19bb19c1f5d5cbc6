"""monofit.reporting.document: one page, two renderings with the same tables; numbers carry their
source, key and exact value and are rounded by their uncertainty; text is escaped for HTML
and for Markdown."""
import math
import re

import pytest

from helpers.pages import html_page, markdown_tables, shown_agrees
from monofit.reporting.document import (
    Code,
    Figure,
    Heading,
    Link,
    Number,
    Paragraph,
    Table,
    dotted,
    format_decimals,
    format_significant,
    format_value,
    markdown_escape,
    round_to_uncertainty,
    split_key,
    to_html,
    to_markdown,
)


def test_format_value():
    assert format_value(None) == "\u2014" and format_value(math.nan) == "\u2014"
    assert format_value(True) == "yes" and format_value(False) == "no"
    assert format_value(12) == "12" and format_value("0.1.0") == "0.1.0"
    # without a stated precision: four significant digits, no trailing zeros
    assert format_value(992.7479589312313) == "992.7"
    assert format_value(0.01) == "0.01" and format_value(1.5e-7) == "1.5e-07"
    assert format_value(2.0e8) == "2e+08" and format_value(-0.0) == "0"
    # times: three significant digits; a BIC difference: 0.1
    assert format_value(56.6223, digits=3) == "56.6" and format_value(17.0, digits=3) == "17.0"
    assert format_value(3.57589, decimals=1) == "3.6" and format_value(0.0, decimals=1) == "0.0"
    assert format_value(992.504, uncertainty=0.837067) == "992.50"


@pytest.mark.parametrize("value, uncertainty, shown", [
    (992.504, 0.837067, ("992.50", "0.84")),  # an sd of 0.84: two decimals
    (0.0629536, 0.000159283, ("0.06295", "0.00016")),
    (625.392, 0.0996, ("625.39", "0.10")),  # 0.0996 rounds up to 0.10: two decimals
    (123456.0, 2345.0, ("123500", "2300")),
    (1.0, 3.0, ("1.0", "3.0")),
    (2.3456e8, 1.234e6, ("2.346e+08", "1.2e+06")),
    (1.23456e-7, 2.3e-9, ("1.235e-07", "2.3e-09")),
    (-0.004, 0.12, ("0.00", "0.12")),  # no negative zero
    (9.96, 0.0123, ("9.960", "0.012")),
])
def test_round_to_uncertainty(value, uncertainty, shown):
    """Two significant digits of the uncertainty, the value to the same decimal place."""
    assert round_to_uncertainty(value, uncertainty) == shown
    assert shown_agrees(shown[0], value) and shown_agrees(shown[1], uncertainty)


def test_round_to_uncertainty_without_one():
    assert round_to_uncertainty(992.504, 0.0) == ("992.5", "\u2014")
    assert round_to_uncertainty(992.504, math.nan) == ("992.5", "\u2014")
    assert round_to_uncertainty(math.inf, 1.0) == ("\u2014", "1.0")


def test_significant_and_decimal_digits():
    assert format_significant(0.000159283, 2) == "0.00016"
    assert format_significant(99.96, 3) == "100"
    assert format_significant(1234567.0, 3) == "1.23e+06"
    assert format_decimals(-1146.8480944979, 1) == "-1146.8"


def test_shown_precision_check():
    """A number agrees with its value within half a unit of its last digit, no closer."""
    assert shown_agrees("992.50", 992.504) and not shown_agrees("992.50", 992.506)
    assert shown_agrees("123500", 123456.0) and not shown_agrees("123500", 123300.0)
    assert shown_agrees("2.346e+08", 2.3456e8) and not shown_agrees("2.346e+08", 2.3466e8)
    assert shown_agrees("yes", True) and not shown_agrees("1", True)
    assert shown_agrees("\u2014", None) and shown_agrees("\u2014", math.nan)
    assert shown_agrees("12", 12) and not shown_agrees("12.0", 12)
    assert not shown_agrees("abc", 1.0)


def test_keys_with_dots_round_trip():
    key = dotted("parameters", "K_N_N_per_m", "q02.5")
    assert key == "parameters.K_N_N_per_m.[q02.5]"
    assert split_key(key) == ["parameters", "K_N_N_per_m", "q02.5"]
    assert split_key("a.0.b") == ["a", "0", "b"]


def test_markdown_and_html_hold_the_same_tables(tmp_path):
    blocks = [
        Heading("Section"),
        Paragraph("a | b <c> & d"),
        Table(["name", "value", "link"],
              [["x|y", Number(1 / 3, key="a.[q02.5]", source="r.json"), Link("p", "p.html")],
               ["z", Number(None, key="b"), "plain"]], name="t", caption="cap"),
        Figure("f.png", "a figure"),
    ]
    (tmp_path / "index.html").write_text(to_html("T", blocks), encoding="utf-8")
    (tmp_path / "README.md").write_text(to_markdown("T", blocks), encoding="utf-8")
    page = html_page(tmp_path / "index.html")
    assert page.names == ["t"] and page.images == ["f.png"]
    cell = page.tables[0][1][1]
    assert cell[1] == "0.3333"
    assert cell[0]["data-value"] == repr(1 / 3) and cell[0]["data-key"] == "a.[q02.5]"
    assert cell[0]["data-source"] == "r.json"
    texts = [[text for _, text in row] for row in page.tables[0]]
    assert markdown_tables(tmp_path / "README.md") == [texts]
    assert texts[1][0] == "x|y" and texts[2][1] == "\u2014"
    html = (tmp_path / "index.html").read_text()
    assert "a | b &lt;c&gt; &amp; d" in html and '<a href="p.html">p</a>' in html


HOSTILE = "<script>alert(1)</script> a|b *c* _d_ `e` [f](g) &amp; $x$ ~~h~~ \\"


def _blocks(name):
    return [
        Heading(name),
        Paragraph(name + "\n\n# not a heading\n\n- not a list"),
        Paragraph(("Run ", Code("monofit report `x`"), " on ", name, ".")),
        Table(["scene", "value"], [[Link(name, f"{name}/index.html"), Number(1.5, key="a")],
                                   [name, "plain"]], name="t", caption=name),
        Figure("f.png", caption=name, alt=name),
    ]


def test_markdown_is_escaped(tmp_path):
    """A scene named like markup shows as written in README.md: nothing is injected."""
    markdown = to_markdown(HOSTILE, _blocks(HOSTILE))
    (tmp_path / "README.md").write_text(markdown, encoding="utf-8")
    assert "<script>" not in markdown
    assert markdown_escape("a|b*c") == "a\\|b\\*c"
    tables = markdown_tables(tmp_path / "README.md")
    assert tables[0][1] == [HOSTILE, "1.5"] and tables[0][2] == [HOSTILE, "plain"]
    assert "\n\\# not a heading\n" in markdown and "\n\\- not a list\n" in markdown
    assert "`` monofit report `x` ``" in markdown  # a code span holding a backtick


def test_markdown_renders_to_the_html_text(tmp_path):
    """Rendered by a CommonMark parser with GitHub's tables, the Markdown page shows the
    same text as the HTML page, and no tag of its own."""
    markdown_it = pytest.importorskip("markdown_it")
    parser = markdown_it.MarkdownIt("commonmark").enable(["table", "strikethrough"])
    rendered = parser.render(to_markdown(HOSTILE, _blocks(HOSTILE)))
    page = to_html(HOSTILE, _blocks(HOSTILE))
    assert "<script>" not in rendered and "<script>" not in page
    tags = set(re.findall(r"<(\w+)", rendered))
    assert tags <= {"h1", "h2", "p", "code", "table", "thead", "tbody", "tr", "th", "td",
                    "a", "img", "em"}, tags
    assert rendered.count("<code>") == 1 and rendered.count("<em>") == 2  # two captions
    escaped = HOSTILE.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;") \
        .replace('"', "&quot;")
    assert rendered.count(escaped) >= 6 and page.count(escaped) >= 6
    assert '<a href="%3Cscript%3Ealert' in rendered and '<a href="%3Cscript%3Ealert' in page
