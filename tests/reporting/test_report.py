"""`monofit report`: the pages of a small fit (figures, every number against result.json at
the precision shown, Markdown = HTML), reuse of an up-to-date fit, the index; the committed
reports checked the same way; in headless Chromium, every page fits a 1280 px window (the
test fails instead of skipping under CI=true when no browser runs)."""
import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers.fitcases import SILICA
from helpers.pages import (
    check_numbers,
    check_page,
    chromium,
    html_page,
    markdown_tables,
    measure_layout,
    measure_layouts,
    named_tables,
    run_chromium,
)
from helpers.paths import ROOT
from monofit import load_scene, synthesize, write_peaks
from monofit.cli import main
from monofit.formats.paths import slug
from monofit.reporting import report as report_module
from monofit.reporting.document import (
    PAGE_FORMAT,
    Number,
    Table,
    round_to_uncertainty,
    to_html,
)
from monofit.reporting.report import (
    fit_inputs,
    generate_reports,
    is_current,
    scene_jobs,
    truth_coverage,
    write_index,
)

REPORTS = ROOT / "reports"

SCENE = """# description: a small isolated silica scene for the report tests
name = "tiny-isolated"
""" + SILICA + """
[monolayer]
packing = "square"
interacting = false

[contact]
work_of_adhesion_J_m2 = 0.063

[model]
name = "elastic-longwave"

[measurement]
wavelengths_m = [3e-6, 6e-6, 12e-6, 20e-6, 26e-6, 30e-6]
sigma_Hz = 0.5e6
seed = 3
outlier_fraction = 0.1
outlier_scale_Hz = 40e6

[fit]
parameterisation = "stiffness"
n_walkers = 8
n_starts = 2
max_steps = 300
seed = 5
"""


#: The trace panel an earlier through-traces report left in the folder (figure and numbers).
STALE_PANEL = {"trace.png": b"stale", "trace.json": b"{}"}


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """One report of a tiny scene (fit in this process), shared by the tests below. Its
    folder holds, before the report is written, the trace panel of an earlier dataset made
    through traces (:data:`STALE_PANEL`): the page of this direct dataset must remove it."""
    root = tmp_path_factory.mktemp("report")
    (root / "scenes").mkdir()
    (root / "peaks").mkdir()
    scene_path = root / "scenes" / "tiny-isolated.toml"
    scene_path.write_text(SCENE, encoding="utf-8")
    write_peaks(root / "peaks" / "tiny-isolated.csv", synthesize(load_scene(scene_path)))
    earlier = root / "reports" / "tiny-isolated"
    earlier.mkdir(parents=True)
    for name, content in STALE_PANEL.items():
        (earlier / name).write_bytes(content)
    messages = []
    failures = generate_reports([scene_path], reports_dir=root / "reports",
                                peaks_dir=root / "peaks", echo=messages.append)
    return root, scene_path, failures, messages


def test_report_writes_pages_figures_and_fit(reported):
    root, _, failures, messages = reported
    assert failures == []
    folder = root / "reports" / "tiny-isolated"
    for name in ("index.html", "README.md", "dispersion.png", "modes.png", "residuals.png",
                 "fit/result.json", "fit/chain.h5", "fit/corner.png", "fit/corner.svg",
                 "fit/inputs.json"):
        assert (folder / name).is_file(), name
    # the corner plot's SVG is linked under it, as every other figure's
    page = (folder / "index.html").read_text(encoding="utf-8")
    assert 'href="fit/corner.svg"' in page and 'href="dispersion.svg"' in page
    assert (root / "reports" / "index.html").is_file()
    assert (root / "reports" / "README.md").is_file()
    assert any("fitted" in m for m in messages)


def test_direct_dataset_has_no_trace_panel(reported):
    """No panel, a sentence; and the panel of an earlier through-traces dataset, in the
    folder before the report was written (the fixture's STALE_PANEL), does not outlive it."""
    root, _, _, _ = reported
    folder = root / "reports" / "tiny-isolated"
    assert set(STALE_PANEL) == {"trace.png", "trace.json"}
    assert not (folder / "trace.png").exists() and not (folder / "trace.json").exists()
    assert "trace.png" not in html_page(folder / "index.html").images
    sentence = "No trace is shown: this dataset is the direct path's"
    assert sentence in (folder / "README.md").read_text(encoding="utf-8")


def test_every_number_in_the_tables_is_the_result_json_one(reported):
    root, _, _, _ = reported
    page = root / "reports" / "tiny-isolated" / "index.html"
    result = json.loads((page.parent / "fit" / "result.json").read_text(encoding="utf-8"))
    checked = check_page(page, "fit/result.json")
    # every parameter quantile, every diagnostic and timing is in a table
    assert checked >= 11 * len(result["parameters"]) + len(result["timing_s"]) + 10
    parameters = named_tables(page)["parameters"]
    assert [row[0] for row in parameters[1:]] == list(result["parameters"])
    for row in parameters[1:]:
        entry = result["parameters"][row[0]]
        cells = dict(zip(parameters[0], row))
        inside = entry["q16"] <= entry["truth"] <= entry["q84"]
        assert cells["truth in 68%"] == ("yes" if inside else "no")
        inside = entry["q02.5"] <= entry["truth"] <= entry["q97.5"]
        assert cells["truth in 95%"] == ("yes" if inside else "no")


def test_flagged_outliers_are_listed(reported):
    root, _, _, _ = reported
    folder = root / "reports" / "tiny-isolated"
    result = json.loads((folder / "fit" / "result.json").read_text(encoding="utf-8"))
    markdown = (folder / "README.md").read_text(encoding="utf-8")
    if result["peaks"]["flagged"]:
        flagged = [t for t in markdown_tables(folder / "README.md") if t[0][0] == "data row"]
        assert [int(row[0]) for row in flagged[0][1:]] == \
            [peak["row"] for peak in result["peaks"]["flagged"]]
    else:
        assert "No peak is flagged" in markdown


def test_page_says_how_the_posterior_was_computed(reported):
    root, _, _, _ = reported
    folder = root / "reports" / "tiny-isolated"
    diagnostics = json.loads((folder / "fit" / "result.json").read_text(
        encoding="utf-8"))["diagnostics"]
    # one or two free parameters: the grid, and result.json's reason for it
    assert diagnostics["method"] == "grid" and diagnostics["method_reason"]
    line = f"Posterior: grid ({diagnostics['method_reason']})."
    assert line in (folder / "README.md").read_text(encoding="utf-8")
    assert line in html.unescape((folder / "index.html").read_text(encoding="utf-8"))


def test_index_numbers_are_the_result_json_ones(reported):
    root, _, _, _ = reported
    assert check_page_index(root / "reports") > 0


def check_page_index(folder: Path) -> int:
    """The index has no figure of its own: its numbers (each from a scene's result.json)
    and its Markdown twin."""
    page = folder / "index.html"
    assert html_page(page).tables[0][1][0][1] != ""
    return check_page(page, "", figures=False)


def test_numbers_are_rounded_by_their_uncertainty(reported):
    """Two significant digits of the uncertainty, the value to the same decimal place; a
    time to three significant digits; every number agrees with result.json as shown."""
    root, _, _, _ = reported
    page = root / "reports" / "tiny-isolated" / "index.html"
    result = json.loads((page.parent / "fit" / "result.json").read_text(encoding="utf-8"))
    tables = named_tables(page)
    for row in tables["parameters"][1:]:
        cells = dict(zip(tables["parameters"][0], row))
        entry = result["parameters"][row[0].removesuffix(" (derived)")]
        value, error = round_to_uncertainty(entry["lsq"], entry["lsq_stderr"])
        assert (cells["least squares"], cells["lsq std. error"]) == (value, error)
        assert len(error.replace(".", "").replace("-", "").lstrip("0").split("e")[0]) == 2
        spread = 0.5 * (entry["q84"] - entry["q16"])
        for column, key in (("posterior median", "median"), ("16%", "q16"), ("84%", "q84")):
            assert cells[column] == round_to_uncertainty(entry[key], spread)[0]
    for name, seconds in tables["timing"][1:]:
        digits = seconds.split("e")[0].replace(".", "").lstrip("0")
        assert len(digits) <= 3, (name, seconds)
    assert check_numbers(page, "fit/result.json") > 20


def test_index_counts_free_parameters_only(reported):
    """Springs derived from one work of adhesion are not counted as more successes."""
    parameters = {
        "work_of_adhesion_J_m2": {"truth": 1.0, "q16": 0.9, "q84": 1.1},
        "K_N_N_per_m": {"truth": 1.0, "q16": 0.9, "q84": 1.1, "derived": True},
        "K_S_N_per_m": {"truth": 1.0, "q16": 0.9, "q84": 1.1, "derived": True},
        "jitter_Hz": {"truth": 5.0, "q16": 0.9, "q84": 1.1},
        "outlier_fraction": {"truth": None, "q16": 0.0, "q84": 0.1},
    }
    assert truth_coverage(parameters, "q16", "q84") == (1, 2)
    # a scene that gives the springs: one free parameter, its truth only in the derived ones
    springs = {"work_of_adhesion_J_m2": {"truth": None, "q16": 0.9, "q84": 1.1},
               "K_N_N_per_m": {"truth": 1.0, "q16": 0.9, "q84": 1.1, "derived": True},
               "K_S_N_per_m": {"truth": 1.0, "q16": 0.9, "q84": 1.1, "derived": True}}
    assert truth_coverage(springs, "q16", "q84") == (1, 1)
    springs["K_S_N_per_m"]["truth"] = 2.0
    assert truth_coverage(springs, "q16", "q84") == (0, 1)
    assert truth_coverage({"a": {"truth": None, "q16": 0.0, "q84": 1.0}}, "q16", "q84") == (0, 0)
    root, _, _, _ = reported
    result = json.loads((root / "reports" / "tiny-isolated" / "fit" / "result.json")
                        .read_text(encoding="utf-8"))
    index = named_tables(root / "reports" / "index.html")["scenes"]
    row = dict(zip(index[0], index[1]))
    covered, counted = truth_coverage(result["parameters"], "q16", "q84")
    assert row["truth in 68%"] == f"{covered}/{counted}"


def test_index_escapes_names_in_markdown_and_shows_no_backticks(reported, tmp_path):
    root, _, _, _ = reported
    reports = tmp_path / "reports"
    hostile = "<img src=x onerror=alert(1)>|*b*`c`"
    fit = reports / slug(hostile) / "fit"  # the label is shown, its slug names the folder
    shutil.copytree(root / "reports" / "tiny-isolated" / "fit", fit)
    result = json.loads((fit / "result.json").read_text(encoding="utf-8"))
    result["scene"] = hostile
    (fit / "result.json").write_text(json.dumps(result), encoding="utf-8")
    write_index(reports)
    markdown = (reports / "README.md").read_text(encoding="utf-8")
    assert "[\\<img src=x onerror=alert(1)\\>\\|\\*b\\*\\`c\\`](" in markdown
    assert "<img" not in markdown.replace("\\<img", "")
    assert markdown_tables(reports / "README.md")[0][1][0] == hostile
    page = (reports / "index.html").read_text(encoding="utf-8")
    assert "<img" not in page
    shown = html.escape(hostile, quote=True)
    assert "`" not in page.replace(shown, "")  # code is <code>, not Markdown backticks
    assert "<code>monofit report</code>" in page
    assert check_page_index(reports) > 0


def test_up_to_date_fit_is_reused(reported, monkeypatch):
    """The rerun keeps the fit and writes the page again. Its drawing is recorded here, not
    done (a page is drawn from the fit folder whoever made the fit:
    test_report_writes_pages_figures_and_fit, and for a fit not made in this process
    tests/studies/test_report_fits.py::test_the_page_of_a_committed_fit_folder_is_the_committed_page)."""
    root, scene_path, _, _ = reported
    job = scene_jobs([scene_path], reports_dir=root / "reports", peaks_dir=root / "peaks")[0]
    assert is_current(job)
    result = job.fit_dir / "result.json"
    before = result.read_bytes()
    messages, drawn = [], []
    monkeypatch.setattr(report_module, "write_scene_report",
                        lambda job, **options: drawn.append(job.name))
    assert generate_reports([scene_path], reports_dir=root / "reports",
                            peaks_dir=root / "peaks", echo=messages.append) == []
    assert any("up to date" in m for m in messages)
    assert drawn == ["tiny-isolated"]
    assert result.read_bytes() == before
    # another seed is another fit
    other = scene_jobs([scene_path], reports_dir=root / "reports", peaks_dir=root / "peaks",
                       seed=99)[0]
    assert not is_current(other)
    assert fit_inputs(other)["seed"] == 99


def test_report_bad_scene_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n', encoding="utf-8")
    assert main(["report", str(bad), "--out", str(tmp_path / "r")]) == 2
    assert "bad.toml" in capsys.readouterr().err


def test_report_without_peaks_exits_2(tmp_path, capsys):
    scene = tmp_path / "lonely.toml"
    scene.write_text(SCENE.replace("tiny-isolated", "lonely"), encoding="utf-8")
    assert main(["report", str(scene), "--out", str(tmp_path / "r")]) == 2
    assert "no peaks file" in capsys.readouterr().err


_COMMITTED = sorted(REPORTS.glob("*/fit/result.json"))


@pytest.mark.skipif(not _COMMITTED, reason="no committed reports under reports/")
@pytest.mark.parametrize("result", _COMMITTED, ids=lambda p: p.parent.parent.name)
def test_committed_report_numbers_and_figures(result):
    assert check_page(result.parent.parent / "index.html", "fit/result.json") > 20


@pytest.mark.skipif(not (REPORTS / "index.html").is_file(), reason="no committed index")
def test_committed_index():
    assert check_page_index(REPORTS) > 0


_STUDIES = sorted(REPORTS.glob("calibration/*/summary.json"))


@pytest.mark.skipif(not _STUDIES, reason="no committed calibration study")
@pytest.mark.parametrize("summary", _STUDIES, ids=lambda p: p.parent.name)
def test_committed_calibration_report(summary):
    assert check_page(summary.parent / "index.html", "summary.json") > 20


# --------------------------------------------------------------------------- in a browser

ON_CI = os.environ.get("CI", "").lower() == "true"
WINDOW = (1280, 2000)
#: Every committed page a reader opens: the scene reports, the index, the calibration studies.
_COMMITTED_PAGES = sorted(REPORTS.glob("*/index.html")) + sorted(
    REPORTS.glob("calibration/*/index.html")) + sorted(REPORTS.glob("index.html"))


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A working headless Chromium, or a skip (a failure under CI, where the page test
    must run: ``CI=true``)."""
    work = tmp_path_factory.mktemp("chromium")

    def unavailable(why):
        if ON_CI:
            pytest.fail(f"CI=true and {why}: the page test must run in a browser here "
                        "(.ci/run installs Chromium)")
        pytest.skip(f"{why}: the pages are not rendered in a browser")

    if chromium() is None:
        unavailable("no Chromium on this machine")
    probe = work / "probe.html"
    probe.write_text("<!DOCTYPE html><html><head></head><body><table><tr><td>x</td></tr>"
                     "</table></body></html>", encoding="utf-8")
    try:
        layout = measure_layout(probe, work)
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
        unavailable(f"Chromium does not run ({exc})")
    assert layout["measured"] == 1
    return work


def _fits(layout: dict, page: Path) -> None:
    assert layout["width"] > 1200, layout  # a 1280 px window, less its scroll bar
    assert layout["overflowing"] == [], \
        f"{page}: wider than a {WINDOW[0]} px window: {layout['overflowing']}"
    assert layout["scroll_width"] <= layout["width"], \
        f"{page}: the page scrolls sideways ({layout['scroll_width']} > {layout['width']} px)"
    assert layout["broken_images"] == [], f"{page}: figures not shown: {layout['broken_images']}"


def test_page_renders_in_headless_chromium(reported, browser, tmp_path):
    root, _, _, _ = reported
    pages = [root / "reports" / "tiny-isolated" / "index.html", root / "reports" / "index.html"]
    for page, layout in zip(pages, measure_layouts(pages, browser, *WINDOW), strict=True):
        assert layout["measured"] >= (5 if page.parent.name == "tiny-isolated" else 1)
        _fits(layout, page)
    page = root / "reports" / "tiny-isolated" / "index.html"
    shot = tmp_path / "page.png"
    done = run_chromium([f"--screenshot={shot}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
                         page.as_uri()], browser)
    assert done.returncode == 0, done.stderr[-2000:]
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_layout_check_finds_an_overflowing_table_and_a_missing_figure(browser, tmp_path):
    """The check can fail: a 3000 px table and a cell that cannot wrap overflow a 1280 px
    window, and a figure that is not there is reported; the pages measured in frames of one
    browser (as the committed pages are) measure as the first does alone in a window."""
    (tmp_path / "wide.html").write_text(
        '<!DOCTYPE html><html><head></head><body><table data-table="wide" '
        'style="width: 3000px"><tr><td>x</td></tr></table><img src="missing.png" alt="">'
        "</body></html>", encoding="utf-8")
    # the renderer's own page: one word too long to wrap
    blocks = [Table(["name", "value"], [["x" * 600, Number(1.0, key="a")]], name="long")]
    (tmp_path / "long.html").write_text(to_html("long", blocks), encoding="utf-8")
    layout, long_layout = measure_layouts([tmp_path / "wide.html", tmp_path / "long.html"],
                                          browser, *WINDOW)
    assert [entry["name"] for entry in layout["overflowing"]] == ["wide"]
    assert layout["overflowing"][0]["right"] > 2900
    assert layout["broken_images"] == ["missing.png"]
    with pytest.raises(AssertionError, match="wider than a 1280 px window"):
        _fits(layout, tmp_path / "wide.html")
    assert [entry["name"] for entry in long_layout["overflowing"]] == ["long"]
    assert measure_layout(tmp_path / "wide.html", browser, *WINDOW) == layout


@pytest.fixture(scope="module")
def committed_layouts(browser):
    """The layout of every committed page, each in its own frame of one browser."""
    return dict(zip(_COMMITTED_PAGES, measure_layouts(_COMMITTED_PAGES, browser, *WINDOW),
                    strict=True))


@pytest.mark.skipif(not _COMMITTED_PAGES, reason="no committed reports under reports/")
@pytest.mark.parametrize("page", _COMMITTED_PAGES,
                         ids=lambda p: str(p.parent.relative_to(REPORTS)))
def test_committed_page_fits_a_1280_px_window(committed_layouts, page):
    """Strict for every page the current renderer made (PAGE_FORMAT); a page rendered
    before it (wider tables, six-digit numbers) is an expected failure until `monofit
    report` regenerates it."""
    try:
        _fits(committed_layouts[page], page)
    except AssertionError:
        if page_format(page) < PAGE_FORMAT:
            pytest.xfail(f"{page} was rendered before page format {PAGE_FORMAT}: regenerate it")
        raise


def page_format(page: Path) -> int:
    """The page format a committed HTML page declares (0: none, an older page)."""
    match = re.search(r'<meta name="monofit-page" content="(\d+)">',
                      page.read_text(encoding="utf-8"))
    return int(match.group(1)) if match else 0


@pytest.mark.slow
def test_demo_fits_and_reports_the_interacting_scene(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "reports"
    assert main(["demo", "--out", str(out)]) == 0
    page = out / "silica-interacting" / "index.html"
    assert check_page(page, "fit/result.json") > 40
    result = json.loads((page.parent / "fit" / "result.json").read_text(encoding="utf-8"))
    assert result["scene"] == "silica-interacting" and result["diagnostics"]["converged"]
