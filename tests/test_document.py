"""monofit.reporting.document: one page, two renderings with the same tables; numbers carry their
source, key and exact value."""
import math

from pages import html_page, markdown_tables

from monofit.reporting.document import (
    Figure,
    Heading,
    Link,
    Number,
    Paragraph,
    Table,
    dotted,
    format_value,
    split_key,
    to_html,
    to_markdown,
)


def test_format_value():
    assert format_value(None) == "\u2014" and format_value(math.nan) == "\u2014"
    assert format_value(True) == "yes" and format_value(False) == "no"
    assert format_value(12) == "12"
    assert format_value(992.7479589312313) == "992.748"
    assert format_value(1.5e-7) == "1.5e-07"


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
    assert cell[1] == "0.333333"
    assert cell[0]["data-value"] == repr(1 / 3) and cell[0]["data-key"] == "a.[q02.5]"
    assert cell[0]["data-source"] == "r.json"
    texts = [[text for _, text in row] for row in page.tables[0]]
    assert markdown_tables(tmp_path / "README.md") == [texts]
    assert texts[1][0] == "x|y" and texts[2][1] == "\u2014"
    html = (tmp_path / "index.html").read_text()
    assert "a | b &lt;c&gt; &amp; d" in html and '<a href="p.html">p</a>' in html
