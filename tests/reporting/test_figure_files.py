"""Figure files: the PNG at the chosen dpi with a vector copy (SVG parses, PDF starts as one,
same bytes on a rerun); `monofit plot-peaks --dpi --format --no-zoom`, bad values exit 2."""
import struct
from xml.etree import ElementTree

import pytest
from matplotlib.figure import Figure

from helpers.paths import ROOT
from monofit.cli import main
from monofit.reporting.figure_files import FIGURE_DPI, figure_paths, write_figure

SCENE = ROOT / "data_synthetic" / "scenes" / "silica-interacting.toml"
SVG = "{http://www.w3.org/2000/svg}"


def _png_size(path):
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def _figure():
    figure = Figure(figsize=(4.0, 3.0))
    ax = figure.add_subplot()
    ax.plot([0, 1, 2], [0, 1, 4], label="data")
    ax.set_xlabel("wavenumber k (rad/\u00b5m)")
    return figure


def test_png_at_dpi_and_vector_copies_beside_it(tmp_path):
    paths = write_figure(_figure(), tmp_path / "f.png", dpi=50, formats=("png", "svg", "pdf"))
    assert paths == [tmp_path / "f.png", tmp_path / "f.svg", tmp_path / "f.pdf"]
    assert _png_size(tmp_path / "f.png") == (200, 150)  # 4 x 3 inches at 50 dpi
    root = ElementTree.parse(tmp_path / "f.svg").getroot()
    assert root.tag == f"{SVG}svg"
    assert root.find(f".//{SVG}path") is not None  # the line (and the text as glyphs)
    assert (tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    first = (tmp_path / "f.svg").read_bytes()
    write_figure(_figure(), tmp_path / "f.svg")
    assert (tmp_path / "f.svg").read_bytes() == first  # no date, fixed ids
    assert b"<dc:date>" not in first


def test_bad_format_and_dpi_are_named():
    with pytest.raises(ValueError, match="'eps' is not one of png, svg, pdf"):
        figure_paths("f.png", ["png", "eps"])
    with pytest.raises(ValueError, match="dpi must be a positive whole number"):
        write_figure(_figure(), "f.png", dpi=0)
    assert figure_paths("a/f.png", ["svg", "SVG", ".png"]) == [
        figure_paths("a/f.svg")[0], figure_paths("a/f.png")[0]]


def test_plot_peaks_writes_each_format_with_the_zoom_panel(tmp_path, capsys):
    out = tmp_path / "peaks.png"
    assert main(["plot-peaks", str(SCENE), "--out", str(out), "--format", "png,svg",
                 "--dpi", "40"]) == 0
    assert ElementTree.parse(tmp_path / "peaks.svg").getroot().tag == f"{SVG}svg"
    width, height = _png_size(out)
    assert (width, height) == (440, 208)  # the two-panel figure, 11 x 5.2 inches at 40 dpi
    assert "peaks.svg" in capsys.readouterr().out
    assert main(["plot-peaks", str(SCENE), "--out", str(out), "--no-zoom"]) == 0
    assert _png_size(out) == (7 * FIGURE_DPI, 5 * FIGURE_DPI)


def test_plot_peaks_bad_format_exits_2_naming_it(tmp_path, capsys):
    status = main(["plot-peaks", str(SCENE), "--out", str(tmp_path / "p.png"),
                   "--format", "png,eps"])
    err = capsys.readouterr().err
    assert status == 2 and "Traceback" not in err
    assert "--format 'png,eps': figure format 'eps' is not one of png, svg, pdf" in err
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("value, message", [("0", "--dpi must be positive"),
                                            ("high", "--dpi must be a whole number")])
def test_plot_peaks_bad_dpi_exits_2_from_argparse(tmp_path, capsys, value, message):
    with pytest.raises(SystemExit) as raised:
        main(["plot-peaks", str(SCENE), "--out", str(tmp_path / "p.png"), "--dpi", value])
    assert raised.value.code == 2
    assert message in capsys.readouterr().err
