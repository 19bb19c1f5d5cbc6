"""What `monofit fit` and `monofit show` tell an experimenter: the verdict and its exit
status, mistaken units refused before any fit, messages that name the argument, global
options after the command."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers.fitcases import scene_file, vertical_case
from helpers.paths import ROOT
from monofit.cli import main
from monofit.formats.peaks import write_peaks

FAST = '[fit]\nn_walkers = 8\nn_starts = 2\nseed = 3\nparameterisation = "stiffness"\n'
PEAKS = ROOT / "data_synthetic" / "peaks" / "silica-isolated.csv"


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("monofit: error")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_diameter_typed_in_micrometres_is_refused_at_the_peaks(tmp_path, capsys):
    """A scene without [measurement] and diameter_m = 1.08: every peak's k D is 1e6 times
    too large; exit 2 naming the peaks file, the row and the scene's diameter."""
    scene = scene_file(tmp_path, model="elastic-longwave")
    text = scene.read_text(encoding="utf-8").replace("diameter_m = 1.08e-6", "diameter_m = 1.08")
    scene.write_text(text, encoding="utf-8")
    assert main(["fit", str(PEAKS), "--scene", str(scene), "--out", str(tmp_path / "o")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "silica-isolated.csv: data row 1" in line
    assert "sphere.diameter_m = 1.08" in line and "k D = " in line
    assert not (tmp_path / "o" / "result.json").exists()


def test_peaks_in_micrometres_and_megahertz_are_refused(tmp_path, capsys):
    """wavelength_m in um and f_Hz in MHz under the SI headers: the phase speeds stay
    plausible (um x MHz = m/s), the k D does not."""
    lines = []
    for line in PEAKS.read_text(encoding="utf-8").splitlines():
        if line.startswith(("#", "wavelength_m")):
            lines.append(line)
            continue
        cells = line.split(",")
        lines.append(",".join([repr(float(cells[0]) * 1e6)]
                              + [repr(float(c) / 1e6) if c else c for c in cells[1:]]))
    peaks = tmp_path / "um-MHz.csv"
    peaks.write_text("\n".join(lines) + "\n", encoding="utf-8")
    scene = scene_file(tmp_path, model="elastic-longwave")
    assert main(["fit", str(peaks), "--scene", str(scene), "--out", str(tmp_path / "o")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "um-MHz.csv: data row 1" in line and "k D = " in line


@pytest.mark.slow
def test_a_fit_that_flags_most_peaks_exits_1(tmp_path, capsys):
    """Frequencies halved (a unit slip no range check can see): most peaks lie on no
    branch; the fit ends with the table, verdict failed in result.json, exit 1."""
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(4), fit=FAST)
    bad = dataclasses.replace(peaks, f_Hz=peaks.f_Hz * 0.5)
    write_peaks(tmp_path / "bad.csv", bad)
    out = tmp_path / "out"
    assert main(["fit", str(tmp_path / "bad.csv"), "--scene", str(scene.path), "--out",
                 str(out)]) == 1
    captured = capsys.readouterr()
    assert "value +- sd" in captured.out and "verdict: failed" in captured.out
    assert "no branch explains" in captured.err and "of the 16 peaks" in captured.err
    verdict = json.loads((out / "result.json").read_text(encoding="utf-8"))["verdict"]
    assert verdict["status"] == "failed" and verdict["n_flagged"] > 8
    assert main(["show", str(out)]) == 0
    assert "verdict: failed" in capsys.readouterr().out


def test_missing_files_name_their_argument(tmp_path, capsys):
    scene = scene_file(tmp_path)
    assert main(["fit", str(tmp_path / "none.csv"), "--scene", str(scene), "--out",
                 str(tmp_path / "o")]) == 2
    assert "PEAKS.csv " in _one_line(capsys.readouterr().err)
    assert main(["fit", str(PEAKS), "--scene", str(tmp_path / "none.toml"), "--out",
                 str(tmp_path / "o")]) == 2
    assert "--scene " in _one_line(capsys.readouterr().err)
    for argv in (["resonances", "nope.toml"], ["branches", "nope.toml", "--k", "1e6"],
                 ["plot-peaks", str(scene), "nope.csv", "--out", str(tmp_path / "f.png")]):
        assert main(argv) == 2
        line = _one_line(capsys.readouterr().err)
        assert line.endswith(("nope.toml: no such file", "nope.csv: no such file")), line
        assert "Errno" not in line and ("SCENE.toml nope" in line or "PEAKS.csv nope" in line)


def test_a_semicolon_csv_gets_a_delimiter_hint(tmp_path, capsys):
    peaks = tmp_path / "semi.csv"
    peaks.write_text("wavelength_m;f_Hz;sigma_Hz\n2e-06;1.2e9;1e6\n", encoding="utf-8")
    assert main(["fit", str(peaks), "--scene", str(scene_file(tmp_path)), "--out",
                 str(tmp_path / "o")]) == 2
    assert "semicolon-delimited" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize("argv", [["show", "DIR", "-q"], ["show", "-q", "DIR"],
                                  ["-q", "show", "DIR"]])
def test_quiet_anywhere_on_the_line(argv, capsys):
    folder = str(ROOT / "reports" / "silica-isolated" / "fit")
    assert main([folder if a == "DIR" else a for a in argv]) == 0
    assert "value +- sd" in capsys.readouterr().out


def test_a_scene_key_typo_answers_before_the_numerical_stack(tmp_path):
    """The scene is read before the fit's imports: the typo's one line comes after the
    scene and peaks modules only (generous bound: a loaded machine)."""
    scene = scene_file(tmp_path)
    scene.write_text(scene.read_text(encoding="utf-8").replace("density_kg_m3", "densty_kg_m3",
                                                               1), encoding="utf-8")
    code = ("import sys, monofit.cli; code = monofit.cli.main(sys.argv[1:]); "
            "heavy = [m for m in ('lmfit', 'emcee', 'matplotlib', 'scipy.optimize') "
            "if m in sys.modules]; print(','.join(heavy)); sys.exit(code)")
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", code, "fit", str(PEAKS), "--scene",
                          str(scene), "--out", str(tmp_path / "o")], capture_output=True,
                         text=True, check=False)
    wall = time.perf_counter() - start
    print(f"scene-key typo answered in {wall:.2f} s")
    assert run.returncode == 2
    assert "sphere.densty_kg_m3" in run.stderr and "unknown key" in run.stderr
    assert run.stdout.strip() == ""          # none of the fit's libraries imported
    assert wall < 5.0
