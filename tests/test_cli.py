"""The monofit command line: output formats and exit statuses."""
import csv
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import monofit.cli
import monofit.models
from helpers.paths import ROOT
from monofit import load_scene
from monofit.cli import main

SCENES = ROOT / "data_synthetic" / "scenes"
INTERACTING = str(SCENES / "silica-interacting.toml")
RESONANCE_KEYS = {
    "f_N_Hz", "f_S_Hz", "f_RH_Hz", "f_HR_Hz", "f_RH_iso_Hz", "K_N_N_per_m", "K_S_N_per_m",
    "G_N_N_per_m", "G_S_N_per_m", "c_R_m_per_s", "c_T_m_per_s", "c_L_m_per_s",
}
HEADER = ["k_rad_per_m", "branch", "f_Hz", "u0", "w0", "Q", "Z", "Rtheta"]


def bad_scene(tmp_path):
    text = Path(INTERACTING).read_text(encoding="utf-8")
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("poisson_ratio = 0.17", "poisson_ratio = 0.7", 1),
                    encoding="utf-8")
    return str(path)


def test_resonances_prints_interface_keys(capsys):
    assert main(["resonances", INTERACTING]) == 0
    out = capsys.readouterr().out
    result = json.loads(out)
    assert set(result) == RESONANCE_KEYS
    assert result == monofit.models.resonances(load_scene(INTERACTING).monolayer)
    assert out.startswith("{\n  \"")  # indent 2


@pytest.mark.parametrize("command", [["resonances"], ["branches", "--k", "1e6"]])
def test_bad_scene_exits_2_with_one_line(tmp_path, capsys, command):
    path = bad_scene(tmp_path)
    assert main([command[0], path, *command[1:]]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert "bad.toml" in captured.err
    assert "sphere.poisson_ratio = 0.7" in captured.err
    assert "Traceback" not in captured.err


def test_missing_scene_file_exits_2(tmp_path, capsys):
    assert main(["resonances", str(tmp_path / "absent.toml")]) == 2
    captured = capsys.readouterr()
    assert "absent.toml" in captured.err
    assert "Traceback" not in captured.err


def test_toml_syntax_error_exits_2(tmp_path, capsys):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n", encoding="utf-8")
    assert main(["resonances", str(path)]) == 2
    assert "broken.toml: not valid TOML" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    [],
    ["nonsense"],
    ["resonances"],
    ["branches", INTERACTING, "--k", "1e6,abc"],
    ["branches", INTERACTING, "--k", "1e6,-2e6"],
    ["branches", INTERACTING, "--k", "nan"],
    ["branches", INTERACTING, "--k", "1e6", "--model", "no-such-model"],
    ["branches", INTERACTING, "--k-min", "1e5", "--k-max", "3e6", "--n", "ten"],
])
def test_malformed_arguments_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize(("options", "message"), [
    ([], "give the wavenumbers"),
    (["--k", "1e6", "--n", "5"], "--k cannot be combined with --n"),
    (["--k-min", "1e5", "--k-max", "3e6"], "missing --n"),
    (["--k-min", "0", "--k-max", "3e6", "--n", "5"], "--k-min must be positive"),
    (["--k-min", "3e6", "--k-max", "1e5", "--n", "5"], "--k-max must be finite and larger"),
    (["--k-min", "1e5", "--k-max", "inf", "--n", "5"], "--k-max must be finite and larger"),
    (["--k-min", "1e5", "--k-max", "3e6", "--n", "1"], "--n must be at least 2"),
])
def test_bad_wavenumber_options_exit_2(capsys, options, message):
    assert main(["branches", INTERACTING, *options]) == 2
    captured = capsys.readouterr()
    assert message in captured.err
    assert captured.out == ""


def parse_branches(text):
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0] == HEADER
    parsed = [(float(r[0]), int(r[1]), *map(float, r[2:])) for r in rows[1:]]
    assert all(len(r) == len(HEADER) for r in rows)
    return parsed


def test_branches_csv_to_stdout(capsys):
    assert main(["branches", INTERACTING, "--k-min", "1e5", "--k-max", "3e6", "--n", "5",
                 "--model", "elastic-full"]) == 0
    rows = parse_branches(capsys.readouterr().out)
    assert rows
    c_T = load_scene(INTERACTING).monolayer.substrate.c_T
    ks = sorted({row[0] for row in rows})
    assert len(ks) <= 5 and ks[0] >= 1e5 and ks[-1] <= 3e6
    for k in ks:
        at_k = [row for row in rows if row[0] == k]
        assert [row[1] for row in at_k] == list(range(len(at_k)))
        frequencies = [row[2] for row in at_k]
        assert frequencies == sorted(frequencies)
        assert all(math.isfinite(f) and f > 0 for f in frequencies)
        assert max(frequencies) < c_T * k / (2 * math.pi)  # elastic: below the shear cone


def test_dispersion_error_exits_1(monkeypatch, capsys):
    def failing_solve(monolayer, k, model):
        raise monofit.models.DispersionError("no bracket at k = 1e6 rad/m")

    monkeypatch.setattr(monofit.models, "solve", failing_solve)  # the CLI imports it per call
    assert main(["branches", INTERACTING, "--k", "1e6"]) == 1
    captured = capsys.readouterr()
    assert "no bracket at k = 1e6 rad/m" in captured.err
    assert "Traceback" not in captured.err
    assert captured.out == ""


def test_branches_csv_to_file_matches_solve(tmp_path, capsys):
    out = tmp_path / "branches.csv"
    assert main(["branches", INTERACTING, "--k", "1e6,2e6", "--out", str(out)]) == 0
    assert capsys.readouterr().out == ""
    rows = parse_branches(out.read_text(encoding="utf-8"))
    # The scene's model is "auto": without peaks, the most complete model (elastic-discrete).
    dispersion = monofit.models.solve(load_scene(INTERACTING).monolayer, [1e6, 2e6],
                                      model="elastic-discrete")
    expected = [
        (float(k), j, float(f), *map(float, modes))
        for k, fs, ms in zip(dispersion.k, dispersion.f_Hz, dispersion.modes)
        for j, (f, modes) in enumerate(zip(fs, ms)) if not math.isnan(f)
    ]
    assert rows == expected  # %.17g round-trips every float exactly


def test_python_dash_m_monofit_is_the_cli():
    result = subprocess.run([sys.executable, "-m", "monofit", "resonances", INTERACTING],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)) == RESONANCE_KEYS


def test_branches_stitched_reports_its_crossover(capsys):
    assert main(["branches", INTERACTING, "--k", "2e5,2e6", "--model", "stitched"]) == 0
    captured = capsys.readouterr()
    assert "stitched: elastic-full below k =" in captured.err
    rows = captured.out.strip().splitlines()
    assert rows[0] == "k_rad_per_m,branch,f_Hz,u0,w0,Q,Z,Rtheta" and len(rows) > 3


# --------------------------------------------------------------------------- traces


@pytest.fixture(scope="module")
def one_period_scene(tmp_path_factory):
    """silica-isolated measured at one grating period (3 um): fast to simulate."""
    text = (ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml").read_text()
    start = text.index("wavelengths_m =")
    end = text.index("\n", start)
    path = tmp_path_factory.mktemp("scene") / "one.toml"
    path.write_text(text[:start] + "wavelengths_m = [3e-6]" + text[end:])
    return path


def test_synth_traces_then_extract(one_period_scene, tmp_path, capsys):
    traces = tmp_path / "traces"
    assert main(["-q", "synth-traces", str(one_period_scene), "--out", str(traces),
                 "--seed", "2", "--snr", "200"]) == 0
    files = sorted(traces.glob("*.csv"))
    assert [f.name for f in files] == ["silica-isolated_00.csv"]
    out = tmp_path / "peaks.csv"
    assert main(["-q", "extract", str(traces), "--out", str(out)]) == 0
    peaks = monofit.read_peaks(out)
    assert peaks.sigma_Hz is not None and len(peaks) >= 2
    text = out.read_text()
    assert text.splitlines()[next(i for i, line in enumerate(text.splitlines())
                                  if not line.startswith("#"))] == \
        "wavelength_m,f_Hz,sigma_Hz,fwhm_Hz,fwhm_sigma_Hz"
    assert peaks.fwhm_Hz is not None and np.all(peaks.fwhm_sigma_Hz > 0)
    assert "candidate lines below the criterion left out in 1 traces" in text
    true = monofit.models.solve(load_scene(one_period_scene).monolayer,
                                [2 * math.pi / 3e-6]).f_Hz[0]
    for f_true in true[[0, 2]]:  # the vertical branches (tests/studies/test_synth_traces.py)
        index = int(abs(peaks.f_Hz - f_true).argmin())
        assert abs(peaks.f_Hz[index] - f_true) < 4 * peaks.sigma_Hz[index]


@pytest.mark.parametrize("make", ["missing", "empty-folder", "not-a-trace"])
def test_extract_bad_input_exits_2(tmp_path, capsys, make):
    target = tmp_path / "in"
    if make == "empty-folder":
        target.mkdir()
    elif make == "not-a-trace":
        target = tmp_path / "bad.csv"
        target.write_text("# wavelength_m: 3e-6\ntime_s,signal\n0,1\n1,x\n")
    assert main(["extract", str(target), "--out", str(tmp_path / "p.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("monofit: error:")
    assert not (tmp_path / "p.csv").exists()


def test_synth_traces_bad_option_exits_2(one_period_scene, tmp_path, capsys):
    assert main(["synth-traces", str(one_period_scene), "--out", str(tmp_path),
                 "--snr", "-1"]) == 2
    assert "snr" in capsys.readouterr().err


def test_fit_on_an_empty_trace_folder_exits_2(tmp_path, capsys):
    folder = tmp_path / "traces"
    folder.mkdir()
    assert main(["fit", str(folder), "--scene", str(SCENES / "silica-isolated.toml"),
                 "--out", str(tmp_path / "fit")]) == 2
    assert "no trace files" in capsys.readouterr().err


def test_fit_tells_traces_from_peaks(tmp_path):
    from monofit.api import is_trace_source

    trace = tmp_path / "t.csv"
    trace.write_text("# wavelength_m: 3e-6\n\ntime_s,signal\n0,1\n")
    peaks = tmp_path / "p.csv"
    peaks.write_text("# time_s, in a note\nwavelength_m,f_Hz\n3e-6,1e8\n")
    assert is_trace_source(trace) and is_trace_source(tmp_path)
    assert not is_trace_source(peaks) and not is_trace_source(tmp_path / "missing.csv")


def test_demo_message_names_the_posterior_method(tmp_path, monkeypatch, capsys):
    """The demo says which posterior runs (the grid for the demo's two free parameters),
    not emcee alone; the fit itself is replaced here (the reporting test runs it)."""
    from monofit.reporting import report

    calls = []
    monkeypatch.setattr(report, "generate_reports",
                        lambda scenes, **options: calls.append(scenes) or [])
    assert main(["demo", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert len(calls) == 1
    assert "posterior (emcee)" not in err
    assert "quadrature on a grid for one or two free parameters, else emcee" in err


def test_examples_lists_every_shipped_scene_with_its_peaks(capsys, tmp_path):
    from monofit import read_peaks
    from monofit.formats.benchmarks import benchmark_files, benchmark_names

    assert monofit.cli.main(["examples"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split("\t")[0] for line in lines] == list(benchmark_names())
    for line in lines:
        name, count, description = line.split("\t")
        assert count == f"{len(read_peaks(benchmark_files(name)[1]))} peaks", name
        assert description, name
    # --copy writes the very files; a second copy replaces nothing
    assert monofit.cli.main(["examples", "--copy", str(tmp_path / "ex")]) == 0
    for name in benchmark_names():
        for source in benchmark_files(name):
            copied = tmp_path / "ex" / source.parent.name / source.name
            assert copied.read_bytes() == source.read_bytes()
    edited = tmp_path / "ex" / "scenes" / "silica-isolated.toml"
    edited.write_text("# mine\n", encoding="utf-8")
    assert monofit.cli.main(["examples", "--copy", str(tmp_path / "ex")]) == 0
    assert edited.read_text(encoding="utf-8") == "# mine\n"
    assert "already there left as they were" in capsys.readouterr().err


def test_a_shipped_scene_name_stands_for_its_file(capsys, tmp_path, monkeypatch):
    from monofit.formats.benchmarks import benchmark_files

    monkeypatch.chdir(tmp_path)   # no checkout here
    scene_file, _ = benchmark_files("silica-isolated")
    assert monofit.cli.main(["resonances", str(scene_file)]) == 0
    by_path = json.loads(capsys.readouterr().out)
    assert monofit.cli.main(["resonances", "silica-isolated"]) == 0
    assert json.loads(capsys.readouterr().out) == by_path
    # a file of that name in the working directory wins; an unknown name is a missing file
    (tmp_path / "silica-isolated").write_text("not toml [", encoding="utf-8")
    assert monofit.cli.main(["resonances", "silica-isolated"]) == 2
    assert monofit.cli.main(["resonances", "silica-isolate"]) == 2
    assert "SCENE.toml silica-isolate: no such file" in capsys.readouterr().err


def test_the_uncertainty_choices_are_the_extractions():
    """The parser writes the extraction's methods out (it must not import the extraction);
    both lists are the same, in the same order."""
    from monofit.cli import EXTRACTION_UNCERTAINTIES
    from monofit.extraction import UNCERTAINTIES

    assert EXTRACTION_UNCERTAINTIES == tuple(UNCERTAINTIES)
