"""`monofit calibrate` (with `--chain`, with `--repeat`) as a user sees it: every line it
writes to stderr, from the start line through the progress lines to the report line, and the
one line of a Ctrl-C (exit 130). The studies and their report writers are replaced by
recorders, so each test runs in well under a second; the studies themselves are tested in
tests/studies/ (test_calibration.py, test_chain_calibration.py, test_repeats.py)."""
from pathlib import Path
from types import SimpleNamespace

import pytest

from monofit.cli import main
from monofit.reporting import repeats_page, report
from monofit.studies import calibration, chain_calibration, repeats

SCENES = Path(__file__).resolve().parents[1] / "data_synthetic" / "scenes"
ISOLATED = SCENES / "silica-isolated.toml"
SPREAD = SCENES.parent / "realistic" / "scenes" / "silica-isolated-spread.toml"

#: The rows the fake study reports, one per progress line: each state a row can be in.
ROWS = (
    {"status": "ok", "converged": True, "index": 0, "wall_s": 1.25, "worker": "h:1"},
    {"status": "ok", "converged": False, "index": 2, "wall_s": "3.5", "worker": "h:2"},
    {"status": "failed", "index": 1, "wall_s": None},
)


class _Summary:
    def verdict(self) -> str:
        return "the verdict"


def _fake_study(seen, interrupt_after=None):
    """A study that reports `ROWS` through its progress callback (raising KeyboardInterrupt
    after `interrupt_after` of them) and returns a summary, a batch and a study."""

    def study(scene, n, out_dir, **options):
        seen["call"] = (str(scene), n, Path(out_dir), options["study_seed"],
                        options["settings"].n_walkers, options["settings"].max_steps,
                        options["scheduler"], options["n_workers"])
        for done, row in enumerate(ROWS, start=1):
            if done - 1 == interrupt_after:
                raise KeyboardInterrupt
            options["progress"](done, n, row)
        batch = SimpleNamespace(n_done=3, n_skipped=1, n_lost=0)
        return _Summary(), batch, "study"

    return study


def _record_reports(monkeypatch, seen):
    def writer(name):
        def write(summary, study, out, batch=None):
            seen.setdefault("written", []).append((name, study, Path(out), batch.n_done))
        return write

    monkeypatch.setattr(report, "write_calibration_report", writer("calibration"))
    monkeypatch.setattr(repeats_page, "write_repeat_report", writer("repeat"))
    monkeypatch.setattr(report, "write_index",
                        lambda folder: seen.setdefault("index", []).append(Path(folder)))


@pytest.mark.parametrize(("flags", "module", "function", "start", "noun"), [
    ([], calibration, "run_calibration", "3 fits of silica-isolated", "fit"),
    (["--chain"], chain_calibration, "run_chain_calibration",
     "3 whole-chain fits of silica-isolated", "fit"),
    (["--repeat"], repeats, "run_repeats", "3 repeated simulations of silica-isolated",
     "draw"),
], ids=["peaks", "chain", "repeat"])
def test_calibrate_lines_from_start_to_report(tmp_path, capsys, monkeypatch, flags, module,
                                              function, start, noun):
    """The start line names the count, the kind and the scene, the folder and the cluster;
    a progress line per finished task gives its index, its state (ok, ok but not converged,
    failed), its seconds and its worker; then the totals with the verdict and the page."""
    seen = {}
    monkeypatch.setattr(module, function, _fake_study(seen))
    _record_reports(monkeypatch, seen)
    out = tmp_path / "study"
    assert main(["calibrate", str(ISOLATED), "--n", "3", "--seed", "7", "--walkers", "16",
                 "--max-steps", "900", "--workers", "2", "--out", str(out), *flags]) == 0
    assert seen["call"] == (str(ISOLATED), 3, out, 7, 16, 900, None, 2)
    assert seen["written"] == [("repeat" if noun == "draw" else "calibration", "study", out, 3)]
    assert "index" not in seen  # --out outside reports/calibration: no index to rewrite
    plural = noun + "s"
    assert capsys.readouterr().err.splitlines() == [
        f"monofit: calibrate: {start} into {out} (a local cluster of 2 workers)",
        f"monofit: calibrate: [1/3] {noun} 0 (ok) in 1.2 s on h:1",
        f"monofit: calibrate: [2/3] {noun} 2 (ok, not converged) in 3.5 s on h:2",
        f"monofit: calibrate: [3/3] {noun} 1 (failed) in 0.0 s on ?",
        f"monofit: calibrate: 3 {plural} done, 1 already there, 0 lost; the verdict",
        f"monofit: calibrate: report {out / 'index.html'}",
    ]


@pytest.mark.parametrize(("flags", "module", "function", "noun"), [
    ([], calibration, "run_calibration", "fit"),
    (["--chain"], chain_calibration, "run_chain_calibration", "fit"),
    (["--repeat"], repeats, "run_repeats", "draw"),
], ids=["peaks", "chain", "repeat"])
def test_calibrate_ctrl_c_is_one_line_with_what_is_saved(tmp_path, capsys, monkeypatch,
                                                         flags, module, function, noun):
    """Ctrl-C after two finished tasks: exit 130, no report, and one line that counts what
    was done, names the table that keeps it and says how to resume."""
    seen = {}
    monkeypatch.setattr(module, function, _fake_study(seen, interrupt_after=2))
    _record_reports(monkeypatch, seen)
    out = tmp_path / "study"
    assert main(["calibrate", str(ISOLATED), "--n", "5", "--out", str(out),
                 "--scheduler", "tcp://x:1", *flags]) == 130
    assert "written" not in seen
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert lines[0].endswith(f"into {out} (tcp://x:1)"), lines[0]
    assert len(lines) == 4
    assert lines[-1] == (
        f"monofit: calibrate: interrupted after 2 of the 5 {noun}s to do; the finished "
        f"{noun}s are saved in {out / 'results.csv'}; rerun the same command to resume")


def test_calibrate_rewrites_the_reports_index_of_its_default_folder(tmp_path, capsys,
                                                                     monkeypatch):
    """A calibration study in reports/calibration/ of a reports folder that has its index
    page rewrites that index; a repeat study does not."""
    seen = {}
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reports" / "calibration").mkdir(parents=True)
    (tmp_path / "reports" / "index.html").write_text("<html></html>", encoding="utf-8")
    monkeypatch.setattr(calibration, "run_calibration", _fake_study(seen))
    monkeypatch.setattr(repeats, "run_repeats", _fake_study(seen))
    _record_reports(monkeypatch, seen)
    assert main(["calibrate", str(SPREAD), "--n", "3"]) == 0
    assert seen["written"][-1][2] == Path("reports") / "calibration" / "silica-isolated-spread"
    assert seen["index"] == [Path("reports")]
    assert main(["calibrate", str(SPREAD), "--n", "3", "--repeat"]) == 0
    assert seen["written"][-1][2] == Path("reports") / "repeats" / "silica-isolated-spread"
    assert seen["index"] == [Path("reports")]
    capsys.readouterr()
