"""The inputs of ``monofit report`` beyond the committed ones: any peaks file for one scene,
and an existing fit folder shown without a refit (its scene and peaks found, its files
copied byte for byte)."""
import shutil
from pathlib import Path

import pytest

from helpers.paths import ROOT
from monofit.cli import main
from monofit.errors import InputError
from monofit.formats.record import (
    CHAIN_FILE,
    CORNER_FILE,
    CORNER_VECTOR_FILE,
    INPUTS_FILE,
    RESULT_FILE,
)
from monofit.studies.report_fits import adopt_fit, fit_folder_job, scene_jobs

SCENE = ROOT / "data_synthetic" / "scenes" / "silica-interacting.toml"
PEAKS = ROOT / "data_synthetic" / "peaks" / "silica-interacting.csv"
FIT = ROOT / "reports" / "silica-interacting" / "fit"


def _fit_copy(tmp_path, *, inputs=True):
    folder = tmp_path / "my-fit"
    folder.mkdir()
    for name in (RESULT_FILE, CHAIN_FILE, CORNER_FILE) + ((INPUTS_FILE,) if inputs else ()):
        shutil.copyfile(FIT / name, folder / name)
    if (FIT / CORNER_VECTOR_FILE).is_file():   # a fit written before SVGs has none
        shutil.copyfile(FIT / CORNER_VECTOR_FILE, folder / CORNER_VECTOR_FILE)
    return folder


def test_a_peaks_file_of_any_name_is_the_one_scene_s_peaks(tmp_path):
    peaks = tmp_path / "measured on tuesday.csv"
    shutil.copyfile(PEAKS, peaks)
    job, = scene_jobs([SCENE], reports_dir=tmp_path / "out", peaks_path=peaks)
    assert job.peaks_path == peaks and job.scene_path == SCENE
    assert job.out_dir == tmp_path / "out" / "silica-interacting"
    default, = scene_jobs([SCENE], reports_dir=tmp_path / "out")
    assert default.peaks_path != peaks   # without it, the committed peaks
    with pytest.raises(InputError, match="one peaks file is for one scene, got 2 scenes"):
        scene_jobs([SCENE, ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml"],
                   reports_dir=tmp_path / "out", peaks_path=peaks)
    with pytest.raises(InputError, match="--peaks .*nope.csv: no such file"):
        scene_jobs([SCENE], reports_dir=tmp_path / "out", peaks_path=tmp_path / "nope.csv")


def test_every_scene_of_a_report_run_gets_its_own_peaks_file(tmp_path):
    jobs = scene_jobs(reports_dir=tmp_path / "out")
    assert len(jobs) >= 2
    for job in jobs:
        assert job.peaks_path.name == job.scene_path.with_suffix(".csv").name, job.name


def test_a_fit_folder_finds_its_scene_and_peaks_and_is_copied_as_it_is(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)   # inputs.json names the files relative to the checkout
    folder = _fit_copy(tmp_path)
    job = fit_folder_job(folder, reports_dir=tmp_path / "out")
    assert job.scene_path.resolve() == SCENE and job.peaks_path.resolve() == PEAKS
    assert job.out_dir == tmp_path / "out" / "silica-interacting" and job.seed == 1
    adopt_fit(job, folder)
    for name in (RESULT_FILE, CHAIN_FILE, CORNER_FILE, INPUTS_FILE):
        assert (job.fit_dir / name).read_bytes() == (FIT / name).read_bytes(), name
    adopt_fit(job, job.fit_dir)   # the folder itself: nothing to copy, nothing lost
    assert (job.fit_dir / RESULT_FILE).read_bytes() == (FIT / RESULT_FILE).read_bytes()
    # a report's scene folder stands for its fit/
    assert fit_folder_job(FIT.parent, reports_dir=tmp_path / "o2").scene_path == job.scene_path


def test_a_fit_folder_without_its_scene_or_chain_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)   # where result.json's peaks path leads nowhere
    folder = _fit_copy(tmp_path, inputs=False)
    with pytest.raises(InputError, match="scene file is not at hand.*give it with --scene"):
        fit_folder_job(folder, reports_dir=tmp_path / "out")
    with pytest.raises(InputError, match="peaks file is not at hand.*--peaks"):
        fit_folder_job(folder, scene_path=SCENE, reports_dir=tmp_path / "out")
    job = fit_folder_job(folder, scene_path=SCENE, peaks_path=PEAKS,
                         reports_dir=tmp_path / "out")
    assert job.name == "silica-interacting"
    (folder / CHAIN_FILE).unlink()
    with pytest.raises(InputError, match="has no chain.h5"):
        fit_folder_job(folder, scene_path=SCENE, peaks_path=PEAKS,
                       reports_dir=tmp_path / "out")


def test_report_of_a_fit_folder_without_a_scene_exits_2_in_one_line(tmp_path, monkeypatch,
                                                                    capsys):
    monkeypatch.chdir(tmp_path)
    folder = _fit_copy(tmp_path, inputs=False)
    assert main(["report", str(folder), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scene" in err[0] and "my-fit" in err[0], err
    assert not (tmp_path / "out").exists()   # nothing written, nothing fitted
    assert main(["report", str(folder), "--scene", str(SCENE), "--peaks",
                 str(tmp_path / "nope.csv"), "--out", str(tmp_path / "out")]) == 2
    assert "--peaks" in capsys.readouterr().err


@pytest.mark.long
def test_the_page_of_a_committed_fit_folder_is_the_committed_page(tmp_path, monkeypatch):
    """Shown without a refit, a committed fit gives its committed page, to the byte. Its
    figures are made but not drawn to files (the page's text does not read them; pages'
    figure files are checked in tests/reporting/test_report.py and test_figure_files.py):
    each one asked for is a figure the committed page shows."""
    from helpers.pages import html_page
    from monofit.reporting import scene_page
    from monofit.reporting.report import generate_reports

    monkeypatch.chdir(ROOT)
    asked = []
    monkeypatch.setattr(scene_page, "write_figure",
                        lambda figure, path, **options: asked.append(Path(path).name))
    folder = _fit_copy(tmp_path)
    assert generate_reports(reports_dir=tmp_path / "out", fit_dirs=[folder]) == []
    for name in ("index.html", "README.md"):
        written = (tmp_path / "out" / "silica-interacting" / name).read_text(encoding="utf-8")
        assert written == (FIT.parent / name).read_text(encoding="utf-8"), name
    shown = html_page(FIT.parent / "index.html").images
    assert asked and set(asked) <= set(shown), (asked, shown)
