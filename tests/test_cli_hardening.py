"""The command line against hostile and careless input: nothing written outside
an output folder, one fit per folder, extreme values refused with the key and value, Ctrl-C
in one line with exit 130, and the chain resumed after it."""
import importlib
import json
from pathlib import Path

import numpy as np
import pytest

import monofit.models
from helpers.fitcases import vertical_case
from monofit.cli import main
from monofit.formats.files import folder_lock
from monofit.formats.peaks import write_peaks
from monofit.inference import posterior, workflow

SCENES = Path(__file__).resolve().parents[1] / "data_synthetic" / "scenes"
ISOLATED = SCENES / "silica-isolated.toml"


def edited_scene(tmp_path, old, new, filename="s.toml", source=ISOLATED):
    text = source.read_text(encoding="utf-8")
    assert old in text, old
    path = tmp_path / filename
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


def renamed(tmp_path, name, filename="s.toml"):
    return edited_scene(tmp_path, 'name = "silica-isolated"', f"name = {json.dumps(name)}",
                        filename)


def one_line_error(capsys, *pieces, before=0):
    """The error is one line (after `before` lines of progress), naming every piece."""
    err = capsys.readouterr().err
    assert err.count("\n") == 1 + before, err
    assert "Traceback" not in err
    err = err.splitlines()[-1]
    for piece in pieces:
        assert piece in err, (piece, err)
    return err


def files_under(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


# --------------------------------------------------------------------------- item 3 and 5


@pytest.mark.parametrize(("old", "new", "pieces"), [
    ("youngs_modulus_Pa = 73e9", "youngs_modulus_Pa = 1e308",
     ["sphere.youngs_modulus_Pa = 1e+308", "c_T"]),
    ("youngs_modulus_Pa = 73e9", "youngs_modulus_Pa = 1e-308",
     ["sphere.youngs_modulus_Pa = 1e-308", "shear modulus mu", "underflows"]),
    ("density_kg_m3 = 2200.0", "density_kg_m3 = 1e-300",
     ["sphere.density_kg_m3 = 1e-300", "= inf m/s"]),
    ("work_of_adhesion_J_m2 = 0.063", "work_of_adhesion_J_m2 = 1e308",
     ["contact.work_of_adhesion_J_m2 = 1e+308", "F_DMT = 2 pi w R_c = inf N"]),
    ("work_of_adhesion_J_m2 = 0.063", "work_of_adhesion_J_m2 = 1e-308",
     ["contact.work_of_adhesion_J_m2 = 1e-308", "underflows below the smallest normal float"]),
])
@pytest.mark.parametrize("command", [["resonances"], ["synth", "--out", "x.csv"],
                                     ["branches", "--k", "1e6"]])
def test_extreme_values_exit_2_naming_key_and_value(tmp_path, capsys, monkeypatch, old, new,
                                                    pieces, command):
    monkeypatch.chdir(tmp_path)
    path = edited_scene(tmp_path, old, new)
    argv = [command[0], str(path), *command[1:]]
    assert main(argv) == 2
    one_line_error(capsys, str(path), *pieces)
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize(("value", "pieces"), [
    ("[1e308]", ["measurement.wavelengths_m[0] = 1e+308", "k D = 6.79e-314"]),
    ("[1e-308]", ["measurement.wavelengths_m[0] = 1e-308", "k = inf rad/m"]),
])
@pytest.mark.parametrize("command", ["resonances", "synth"])
def test_wavelength_giving_k_out_of_range_exits_2(tmp_path, capsys, value, pieces, command):
    path = edited_scene(tmp_path, "wavelengths_m = [2e-6,", f"wavelengths_m = {value} #")
    argv = [command, str(path)] + (["--out", str(tmp_path / "x.csv")] if command == "synth"
                                   else [])
    assert main(argv) == 2
    one_line_error(capsys, *pieces)


@pytest.mark.parametrize("k", ["1e300", "1e-300"])
def test_branches_with_k_beyond_the_model_exits_2(capsys, k):
    assert main(["branches", str(ISOLATED), "--k", k]) == 2
    one_line_error(capsys, f"--k: {float(k)!r} rad/m", "k D =")


def test_a_26_digit_seed_is_refused_at_load(tmp_path, capsys):
    path = edited_scene(tmp_path, "seed = 1", "seed = 12345678901234567890123456")
    assert main(["resonances", str(path)]) == 2  # at load: even where no seed is used
    one_line_error(capsys, "measurement.seed = 12345678901234567890123456",
                   "from 0 to 999999999999999999")
    with pytest.raises(SystemExit) as info:
        main(["synth", str(ISOLATED), "--out", str(tmp_path / "x.csv"),
              "--seed", "12345678901234567890123456"])
    assert info.value.code == 2


def test_the_seed_limit_of_the_options_is_the_peaks_file_one():
    import monofit.cli
    from monofit.formats.peaks import MAX_SEED

    assert monofit.cli.MAX_SEED == MAX_SEED


def test_f_hz_beyond_any_acoustic_wave_blames_f_hz(tmp_path, capsys):
    peaks = tmp_path / "p.csv"
    peaks.write_text("wavelength_m,f_Hz\n4e-6,1e308\n", encoding="utf-8")
    assert main(["fit", str(peaks), "--scene", str(ISOLATED), "--out",
                 str(tmp_path / "fit")]) == 2
    err = one_line_error(capsys, "column f_Hz = '1e308'", "beyond any acoustic wave")
    assert "column wavelength_m" not in err


def test_plot_peaks_into_a_missing_folder_names_the_out_path(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["plot-peaks", str(ISOLATED), "--out", "missing/dir/x.png"]) == 2
    err = one_line_error(capsys, "'missing/dir/x.png'", "no folder missing/dir")
    assert ".tmp" not in err


def test_a_toml_byte_order_mark_loads(tmp_path, capsys):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + ISOLATED.read_bytes())
    assert main(["resonances", str(path)]) == 0
    with_bom = json.loads(capsys.readouterr().out)
    assert main(["resonances", str(ISOLATED)]) == 0
    assert json.loads(capsys.readouterr().out) == with_bom


def test_a_value_error_of_the_model_exits_2_with_its_message(capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise ValueError("`k` beyond what the solver resolves: 1e+06 rad/m")

    monkeypatch.setattr(monofit.models, "solve", refuse)
    assert main(["branches", str(ISOLATED), "--k", "1e6", "--model", "vertical"]) == 2
    one_line_error(capsys, str(ISOLATED), "the forward model cannot take this scene",
                   "beyond what the solver resolves")


def test_packing_optional_for_isolated_spheres_with_an_area(tmp_path, capsys):
    path = edited_scene(tmp_path, 'packing = "square"', "area_per_sphere_m2 = 4.0e-12")
    assert main(["resonances", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["f_N_Hz"] > 0


# --------------------------------------------------------------------------- item 1: writers


def test_synth_all_writes_a_traversing_name_inside_its_folders(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    renamed(scenes, "../../x")
    peaks_dir, figures_dir = tmp_path / "out" / "peaks", tmp_path / "out" / "figures"
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(peaks_dir),
                 "--figures-dir", str(figures_dir), "--direct"]) == 0
    assert files_under(tmp_path / "out") == ["figures/x.png", "peaks/x.csv"]
    assert files_under(tmp_path) == ["out/figures/x.png", "out/peaks/x.csv", "scenes/s.toml"]
    assert "../../x: " in capsys.readouterr().out  # the label, as written


def test_synth_all_refuses_a_link_out_of_its_folder(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    renamed(scenes, "/x")
    peaks_dir = tmp_path / "peaks"
    peaks_dir.mkdir()
    (tmp_path / "elsewhere.csv").write_text("keep\n", encoding="utf-8")
    (peaks_dir / "x.csv").symlink_to(tmp_path / "elsewhere.csv")
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(peaks_dir),
                 "--no-figures", "--direct"]) == 2
    one_line_error(capsys, "name = '/x'", f"outside the output folder {peaks_dir}")
    assert (tmp_path / "elsewhere.csv").read_text(encoding="utf-8") == "keep\n"


def test_synth_all_refuses_two_names_with_one_file_name(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    renamed(scenes, "a/b", "one.toml")
    renamed(scenes, "a-b", "two.toml")
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(tmp_path / "p"),
                 "--no-figures"]) == 2
    one_line_error(capsys, "gives the file name 'a-b'")
    assert not (tmp_path / "p").exists()


def _calibration_scene(tmp_path, name):
    return edited_scene(tmp_path, 'name = "silica-isolated"', f"name = {json.dumps(name)}",
                        "study.toml")


def test_calibrate_default_folder_of_a_traversing_name_and_its_ctrl_c(tmp_path, capsys,
                                                                      monkeypatch):
    """The default study folder is reports/calibration/<slug>; Ctrl-C there is one line,
    exit 130 (the resume itself: tests/test_calibration.py)."""
    from monofit.studies import calibration

    monkeypatch.chdir(tmp_path)
    seen = {}

    def interrupted_study(scene, n, out_dir, *, progress, **options):
        seen["out"] = Path(out_dir)
        progress(1, n, {"status": "ok", "converged": True, "index": 0, "wall_s": 1.0})
        raise KeyboardInterrupt

    monkeypatch.setattr(calibration, "run_calibration", interrupted_study)
    scene = _calibration_scene(tmp_path, "../../x")
    assert main(["calibrate", str(scene), "--n", "3"]) == 130
    assert seen["out"] == Path("reports") / "calibration" / "x"
    err = capsys.readouterr().err
    last = err.splitlines()[-1]
    assert last == ("monofit: calibrate: interrupted after 1 of the 3 fits to do; the finished "
                    "fits are saved in reports/calibration/x/results.csv; rerun the same "
                    "command to resume")
    assert "Traceback" not in err


def test_calibrate_refuses_a_link_out_of_its_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reports" / "calibration").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "reports" / "calibration" / "x").symlink_to(tmp_path / "elsewhere")
    scene = _calibration_scene(tmp_path, "x")
    assert main(["calibrate", str(scene), "--n", "3"]) == 2
    one_line_error(capsys, "name = 'x' (folder 'x')",
                   "outside the output folder reports/calibration")
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_demo_refuses_a_link_out_of_its_folder(tmp_path, capsys):
    out = tmp_path / "demo"
    out.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (out / "silica-interacting").symlink_to(tmp_path / "elsewhere")
    assert main(["demo", "--out", str(out)]) == 2
    one_line_error(capsys, "name = 'silica-interacting'", f"outside the output folder {out}",
                   before=1)
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_report_folder_of_a_traversing_name_is_inside_the_reports(tmp_path):
    from monofit.reporting.report import scene_jobs

    reports = tmp_path / "rep" / "a" / "b"
    for name, folder in (("../../x", "x"), ("/abs/olute", "abs-olute")):
        scene = renamed(tmp_path, name, f"{folder}.toml")
        write_peaks(tmp_path / f"{folder}.csv", monofit.synthesize(monofit.load_scene(scene)))
        job, = scene_jobs([scene], reports_dir=reports, peaks_dir=tmp_path)
        assert job.out_dir == reports / folder and job.name == name
        assert job.fit_dir == reports / folder / "fit"


def test_report_refuses_a_link_out_of_the_reports(tmp_path, capsys):
    scene = renamed(tmp_path, "../x")
    write_peaks(tmp_path / "x.csv", monofit.synthesize(monofit.load_scene(scene)))
    reports = tmp_path / "rep"
    reports.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (reports / "x").symlink_to(tmp_path / "elsewhere")
    assert main(["report", str(scene), "--out", str(reports), "--max-steps", "200"]) == 2
    one_line_error(capsys, "name = '../x' (folder 'x')", f"outside the output folder {reports}")
    assert list((tmp_path / "elsewhere").iterdir()) == []


def test_fit_refuses_a_chain_linked_out_of_its_folder(tmp_path, capsys):
    out = tmp_path / "fit"
    out.mkdir()
    (tmp_path / "elsewhere.h5").write_bytes(b"keep")
    (out / "chain.h5").symlink_to(tmp_path / "elsewhere.h5")
    peaks = tmp_path / "p.csv"
    write_peaks(peaks, monofit.synthesize(monofit.load_scene(ISOLATED)))
    assert main(["fit", str(peaks), "--scene", str(ISOLATED), "--out", str(out)]) == 2
    one_line_error(capsys, f"--out {out}: chain.h5", f"outside the output folder {out}")
    assert (tmp_path / "elsewhere.h5").read_bytes() == b"keep"


# --------------------------------------------------------------------------- item 2: the lock


def test_a_second_fit_into_a_held_folder_exits_2_at_once(tmp_path, capsys):
    out = tmp_path / "fit"
    peaks = tmp_path / "p.csv"
    write_peaks(peaks, monofit.synthesize(monofit.load_scene(ISOLATED)))
    with folder_lock(out, "fit"):  # as a running `monofit fit` holds it
        assert main(["fit", str(peaks), "--scene", str(ISOLATED), "--out", str(out)]) == 2
    one_line_error(capsys, f"{out}: another fit holds it")
    assert list(out.iterdir()) == []


def test_an_unreadable_chain_is_moved_aside_not_deleted(tmp_path, caplog):
    path = tmp_path / "chain.h5"
    path.write_bytes(b"not an HDF5 file")
    backend = posterior.BufferedHDFBackend(str(path), name=posterior.CHAIN_GROUP)
    assert posterior._resumable(backend, path, "fingerprint", 8, 2) == 0
    aside = tmp_path / "chain.h5.unreadable-1"
    assert aside.read_bytes() == b"not an HDF5 file" and not path.exists()
    assert "moved aside" in caplog.text
    path.write_bytes(b"again")
    assert posterior._resumable(backend, path, "fingerprint", 8, 2) == 0
    assert (tmp_path / "chain.h5.unreadable-2").read_bytes() == b"again"
    assert aside.read_bytes() == b"not an HDF5 file"


# --------------------------------------------------------------------------- item 4: Ctrl-C

FAST = '[fit]\nn_walkers = 8\nn_starts = 2\nseed = 11\nparameterisation = "stiffness"\n'


def interrupt_at(monkeypatch, step):
    """Raise KeyboardInterrupt once the chain has `step` steps on disk (as Ctrl-C would)."""
    original = posterior.BufferedHDFBackend.flush
    raised = []

    def flush(self):
        original(self)
        if not raised and self.iteration >= step:
            raised.append(step)
            raise KeyboardInterrupt

    monkeypatch.setattr(posterior.BufferedHDFBackend, "flush", flush)
    return raised


@pytest.mark.long
def test_ctrl_c_in_a_fit_is_one_line_and_the_chain_resumes(tmp_path, capsys, monkeypatch):
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(2), fit=FAST)
    peaks_path = tmp_path / "peaks.csv"
    write_peaks(peaks_path, peaks)
    out = tmp_path / "out"
    argv = ["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out),
            "--max-steps", "200", "--posterior", "emcee"]  # the chain of emcee is what resumes
    raised = interrupt_at(monkeypatch, 100)
    assert main(argv) == 130
    assert raised == [100]
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == (f"monofit: interrupted at step 100; the chain is saved in "
                                    f"{out / 'chain.h5'}; rerun the same command to resume")
    assert "Traceback" not in err
    assert posterior.stored_steps(out / "chain.h5") == 100
    monkeypatch.undo()
    assert main(argv) in (0, 1)  # 1: not converged in 200 steps
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["diagnostics"]["resumed_from_step"] == 100
    assert result["diagnostics"]["n_steps"] == 200


@pytest.mark.long
def test_ctrl_c_in_a_report_saves_the_chain_and_the_rerun_resumes_it(tmp_path, capsys,
                                                                     monkeypatch, request):
    """Also a name with a slash: one folder, listed in the index."""
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(2), fit=FAST)
    text = scene.path.read_text(encoding="utf-8").replace('name = "test-scene"',
                                                          'name = "runs/a b"')
    scene_path = tmp_path / "scene.toml"
    scene_path.write_text(text, encoding="utf-8")
    write_peaks(tmp_path / "scene.csv", peaks)  # beside the scene, by its file name
    reports = tmp_path / "reports"
    argv = ["report", str(scene_path), "--out", str(reports), "--max-steps", "200"]
    emcee_only = pytest.MonkeyPatch()  # the chain of emcee is what resumes: no grid
    emcee_only.setattr(workflow, "GRID_MAX_DIM", 0)
    request.addfinalizer(emcee_only.undo)
    raised = interrupt_at(monkeypatch, 100)
    assert main(argv) == 130
    assert raised == [100]
    chain = reports / "runs-a-b" / "fit" / "chain.h5"
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == (f"monofit: runs/a b: interrupted at step 100; the chain is "
                                    f"saved in {chain}; rerun the same command to resume")
    assert "Traceback" not in err
    assert posterior.stored_steps(chain) == 100
    monkeypatch.undo()
    assert main(argv) == 0, capsys.readouterr().err
    result = json.loads((chain.parent / "result.json").read_text(encoding="utf-8"))
    assert result["diagnostics"]["resumed_from_step"] == 100
    assert [p.name for p in reports.iterdir() if p.is_dir()] == ["runs-a-b"]
    index = (reports / "README.md").read_text(encoding="utf-8")
    assert "[runs/a b](runs-a-b/index.html)" in index


def test_ctrl_c_elsewhere_is_one_line_and_130(capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    module = importlib.import_module("monofit.models")  # the CLI takes it from there per call
    monkeypatch.setattr(module, "resonances", interrupted)
    assert main(["resonances", str(ISOLATED)]) == 130
    assert capsys.readouterr().err == "monofit: interrupted\n"
