"""`monofit report`: the pages of a small fit (figures, every number against result.json,
Markdown = HTML), reuse of an up-to-date fit, the index; the committed reports checked the
same way; a headless-browser rendering when Chromium is installed."""
import json
import shutil
import subprocess
from pathlib import Path

import pytest
from pages import check_page, html_page, markdown_tables, named_tables

from monofit import load_scene, synthesize, write_peaks
from monofit.cli import main
from monofit.reporting.report import (
    fit_inputs,
    generate_reports,
    is_current,
    scene_jobs,
)

ROOT = Path(__file__).resolve().parents[1]
REPORTS = ROOT / "reports"

SCENE = """# description: a small isolated silica scene for the report tests
name = "tiny-isolated"

[sphere]
diameter_m = 1.08e-6
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17

[substrate]
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17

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


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    """One report of a tiny scene (fit in this process), shared by the tests below."""
    root = tmp_path_factory.mktemp("report")
    (root / "scenes").mkdir()
    (root / "peaks").mkdir()
    scene_path = root / "scenes" / "tiny-isolated.toml"
    scene_path.write_text(SCENE, encoding="utf-8")
    write_peaks(root / "peaks" / "tiny-isolated.csv", synthesize(load_scene(scene_path)))
    messages = []
    failures = generate_reports([scene_path], reports_dir=root / "reports",
                                peaks_dir=root / "peaks", echo=messages.append)
    return root, scene_path, failures, messages


def test_report_writes_pages_figures_and_fit(reported):
    root, _, failures, messages = reported
    assert failures == []
    folder = root / "reports" / "tiny-isolated"
    for name in ("index.html", "README.md", "dispersion.png", "modes.png", "residuals.png",
                 "fit/result.json", "fit/chain.h5", "fit/corner.png", "fit/inputs.json"):
        assert (folder / name).is_file(), name
    assert (root / "reports" / "index.html").is_file()
    assert (root / "reports" / "README.md").is_file()
    assert any("fitted" in m for m in messages)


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


def test_index_numbers_are_the_result_json_ones(reported):
    root, _, _, _ = reported
    assert check_page_index(root / "reports") > 0


def check_page_index(folder: Path) -> int:
    # the index has no figure of its own: check its numbers only
    page = html_page(folder / "index.html")
    assert page.tables and page.tables[0][1][0][1] != ""
    texts = [[[text for _, text in row] for row in table] for table in page.tables]
    assert markdown_tables(folder / "README.md") == texts
    from pages import lookup

    count = 0
    for table in page.tables:
        for row in table[1:]:
            for attrs, text in row:
                if "data-key" in attrs:
                    document = json.loads((folder / attrs["data-source"]).read_text("utf-8"))
                    assert repr(lookup(document, attrs["data-key"])) == attrs["data-value"]
                    count += 1
    return count


def test_up_to_date_fit_is_reused(reported):
    root, scene_path, _, _ = reported
    job = scene_jobs([scene_path], reports_dir=root / "reports", peaks_dir=root / "peaks")[0]
    assert is_current(job)
    result = job.fit_dir / "result.json"
    before = result.read_bytes()
    messages = []
    assert generate_reports([scene_path], reports_dir=root / "reports",
                            peaks_dir=root / "peaks", echo=messages.append) == []
    assert any("up to date" in m for m in messages)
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


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome", "headless_shell"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.skipif(_chromium() is None, reason="no Chromium on this machine: the page is "
                    "not rendered in a browser")
def test_page_renders_in_headless_chromium(reported, tmp_path):
    root, _, _, _ = reported
    page = root / "reports" / "tiny-isolated" / "index.html"
    shot = tmp_path / "page.png"
    subprocess.run([_chromium(), "--headless", "--disable-gpu", "--no-sandbox",
                    f"--screenshot={shot}", "--window-size=1200,3000", page.as_uri()],
                   check=True, timeout=60, capture_output=True)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    dom = subprocess.run([_chromium(), "--headless", "--disable-gpu", "--no-sandbox",
                          "--dump-dom", page.as_uri()], check=True, timeout=60,
                         capture_output=True, text=True).stdout
    assert "tiny-isolated" in dom and "<table" in dom


@pytest.mark.slow
def test_demo_fits_and_reports_the_interacting_scene(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "reports"
    assert main(["demo", "--out", str(out)]) == 0
    page = out / "silica-interacting" / "index.html"
    assert check_page(page, "fit/result.json") > 40
    result = json.loads((page.parent / "fit" / "result.json").read_text(encoding="utf-8"))
    assert result["scene"] == "silica-interacting" and result["diagnostics"]["converged"]
