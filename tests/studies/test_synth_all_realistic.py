"""The realistic benchmark group (``data_synthetic/realistic``): its datasets are what
``synthesize_group("realistic")`` (``monofit synth-all --scenes data_synthetic/realistic/scenes
--peaks-dir data_synthetic/realistic/peaks``) writes, regenerated here at the first grating
period of each scene (its trace draws the first numbers of the seeded noise) and, in the slow
run, whole."""
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.paths import ROOT
from monofit import load_scene, read_peaks
from monofit.formats.benchmarks import group_dirs
from monofit.studies import synth_all

SCENES_DIR, PEAKS_DIR = (ROOT / folder for folder in group_dirs("realistic"))
SCENE_FILES = sorted(SCENES_DIR.glob("*.toml"))
#: The aluminium-film scene's first trace takes about 10 s (the layered response at every
#: wavenumber of the lab spot): in the slow run only.
FIRST_CASES = [pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if "aluminium" in p.stem
                            else []) for p in SCENE_FILES]


def _first_period(scene):
    from dataclasses import replace

    m = scene.measurement
    return replace(scene, measurement=replace(
        m, k_rad_per_m=m.k_rad_per_m[:1],
        wavelengths_m=None if m.wavelengths_m is None else m.wavelengths_m[:1]))


def assert_same_lines(made, committed, where, rows=slice(None)):
    """`made` equals the `rows` of `committed` to 1 % of the smallest stated sigma (other
    BLAS builds change the last bits of a trace's fit; stricter than the ideal datasets'
    1 % of each line's own sigma, and it holds here)."""
    assert_array_equal(made.k_rad_per_m, committed.k_rad_per_m[rows], err_msg=where)
    for name, sigma in (("f_Hz", "sigma_Hz"), ("fwhm_Hz", "fwhm_sigma_Hz")):
        assert_allclose(getattr(made, name), getattr(committed, name)[rows], rtol=0,
                        atol=1e-2 * getattr(committed, sigma)[rows].min(), err_msg=where)
        assert_allclose(getattr(made, sigma), getattr(committed, sigma)[rows], rtol=1e-4,
                        err_msg=where)
    assert dict(made.truth) == dict(committed.truth) and made.seed == committed.seed, where


@pytest.mark.parametrize("scene_file", FIRST_CASES)
def test_committed_realistic_dataset_first_period_is_reproduced(scene_file):
    from monofit.studies.synth_traces import peaks_through_traces

    scene = load_scene(scene_file)
    committed = read_peaks(PEAKS_DIR / f"{scene.name}.csv")
    made = peaks_through_traces(_first_period(scene))[0]
    rows = np.flatnonzero(committed.k_rad_per_m == made.k_rad_per_m[0])
    assert rows.size, f"{scene.name}: no committed peak at its first period: stale file?"
    assert_same_lines(made, committed, f"{scene.name}: first period", rows)


@pytest.mark.slow
@pytest.mark.parametrize("scene_file", SCENE_FILES, ids=[p.stem for p in SCENE_FILES])
def test_committed_realistic_dataset_is_reproduced(scene_file):
    from monofit.studies.synth_traces import peaks_through_traces

    scene = load_scene(scene_file)
    committed = read_peaks(PEAKS_DIR / f"{scene.name}.csv")
    assert_same_lines(peaks_through_traces(scene)[0], committed, scene.name)


def test_synthesize_group_writes_into_the_group_folders(tmp_path, monkeypatch):
    """The group's scenes are read from, and its datasets written to, its own folders under
    the root (the real work is synthesize_all's, replaced here by a recorder)."""
    scenes = tmp_path / "data_synthetic" / "realistic" / "scenes"
    scenes.mkdir(parents=True)
    shutil.copy(SCENE_FILES[0], scenes)
    calls = []
    monkeypatch.setattr(synth_all, "synthesize_all",
                        lambda folder, **options: calls.append((folder, options)) or [])
    assert synth_all.synthesize_group("realistic", root=tmp_path) == []
    (folder, options), = calls
    assert folder == scenes
    assert options["peaks_dir"] == tmp_path / "data_synthetic" / "realistic" / "peaks"
    with pytest.raises(ValueError, match="`group` must be one of"):
        synth_all.synthesize_group("lab", root=tmp_path)
