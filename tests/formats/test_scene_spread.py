"""Scene keys of a disordered monolayer: [contact] stiffness_spread, [sphere] diameter_spread."""
import dataclasses

import numpy as np
import pytest

from helpers.paths import ROOT
from monofit import InputError, load_scene
from monofit.inference.params import build_problem
from monofit.models import response

ISOLATED = (ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml").read_text("utf-8")
INTERACTING = (ROOT / "data_synthetic" / "scenes" / "silica-interacting.toml").read_text("utf-8")


def _spread_scene(tmp_path, text=ISOLATED, stiffness=None, diameter=None):
    if stiffness is not None:
        text = text.replace("[contact]\n", f"[contact]\nstiffness_spread = {stiffness}\n", 1)
    if diameter is not None:
        text = text.replace("[sphere]\n", f"[sphere]\ndiameter_spread = {diameter}\n", 1)
    path = tmp_path / "spread.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_spreads_reach_the_monolayer_and_the_response(tmp_path):
    plain = load_scene(ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml")
    scene = load_scene(_spread_scene(tmp_path, stiffness=0.1, diameter=0.03))
    assert (scene.monolayer.stiffness_spread, scene.monolayer.diameter_spread) == (0.1, 0.03)
    # The scene's springs and diameter are the ensemble's means: unchanged by the keys.
    assert dataclasses.replace(scene.monolayer, stiffness_spread=0.0,
                               diameter_spread=0.0) == plain.monolayer
    k, f = [2 * np.pi / 6e-6], np.linspace(5e7, 3e8, 51)
    spread, single = response(scene.monolayer, k, f), response(plain.monolayer, k, f)
    assert np.max(np.abs(spread - single)) > 0.1 * np.max(np.abs(single))
    zero = load_scene(_spread_scene(tmp_path, stiffness=0, diameter=0.0))
    assert zero.monolayer == plain.monolayer


@pytest.mark.parametrize("key,value,says", [
    ("stiffness", "-0.1", "contact.stiffness_spread = -0.1: must lie in [0, 1)"),
    ("stiffness", "1.0", "contact.stiffness_spread = 1.0: must lie in [0, 1)"),
    ("stiffness", "nan", "contact.stiffness_spread = nan"),
    ("stiffness", '"0.1"', "contact.stiffness_spread = '0.1'"),
    ("diameter", "0.5", "sphere.diameter_spread = 0.5: must lie in [0, 0.5)"),
    ("diameter", "inf", "sphere.diameter_spread = inf"),
])
def test_bad_spreads_name_the_key(tmp_path, key, value, says):
    with pytest.raises(InputError) as error:
        load_scene(_spread_scene(tmp_path, **{key: value}))
    assert says in str(error.value)
    assert str(tmp_path / "spread.toml") in str(error.value)


def test_interacting_spheres_with_a_spread_are_refused(tmp_path):
    with pytest.raises(InputError, match=r"contact.stiffness_spread = 0.1: .*isolated spheres"):
        load_scene(_spread_scene(tmp_path, INTERACTING, stiffness=0.1))
    with pytest.raises(InputError, match=r"sphere.diameter_spread = 0.02: .*isolated spheres"):
        load_scene(_spread_scene(tmp_path, INTERACTING, diameter=0.02))
    assert load_scene(_spread_scene(tmp_path, INTERACTING, stiffness=0.0)).monolayer.G_N > 0


def test_the_fit_takes_a_diameter_spread_only_with_widths(tmp_path):
    """A diameter spread is fitted as its equivalent stiffness spread (fit.md), which only
    measured widths constrain: without fwhm_Hz the fit refuses it, naming the key."""
    from monofit.formats.peaks import Peaks

    scene = load_scene(_spread_scene(tmp_path, diameter=0.05))
    peaks = Peaks(k_rad_per_m=np.array([1e6]), f_Hz=np.array([1.3e8]),
                  sigma_Hz=np.array([1e6]))
    with pytest.raises(InputError, match=r"sphere.diameter_spread = 0.05: the stiffness "
                                         r"spread is a free parameter, .* no fwhm_Hz"):
        build_problem(scene, peaks, "elastic-full")


def test_cli_fit_of_a_spread_scene_exits_2(tmp_path, capsys):
    """The command line in this process (`python -m monofit` is the same entry point:
    tests/test_cli.py::test_python_dash_m_monofit_is_the_cli): exit status 2, the error
    line naming the key and the missing column, no traceback."""
    from monofit.cli import main

    scene = _spread_scene(tmp_path, stiffness=0.2)
    peaks = tmp_path / "peaks.csv"
    peaks.write_text("wavelength_m,f_Hz,sigma_Hz\n6e-06,1.3e8,1e6\n1e-05,1.3e8,1e6\n",
                     encoding="utf-8")
    assert main(["fit", str(peaks), "--scene", str(scene), "--out", str(tmp_path / "fit")]) == 2
    err = capsys.readouterr().err
    last = err.splitlines()[-1]
    assert last.startswith("monofit: error: "), err
    assert "contact.stiffness_spread = 0.2" in last and "fwhm_Hz" in last
    assert "Traceback" not in err


def test_synthetic_peaks_refuse_a_spread(tmp_path):
    from monofit.studies.synth import synthesize

    scene = load_scene(_spread_scene(tmp_path, stiffness=0.1))
    with pytest.raises(InputError, match=r"contact.stiffness_spread = 0.1: synthetic peaks"):
        synthesize(scene, seed=1)


def test_nonzero_spreads_lists_each_spread_with_its_key():
    """One list of the spreads that identical-sphere callers (the fit's problem, the direct
    synthesis) refuse, each with its dotted scene key, zeros left out."""
    from dataclasses import replace

    from monofit.formats.scene import nonzero_spreads
    from monofit.models import Monolayer

    fields = Monolayer.__dataclass_fields__
    assert "stiffness_spread" in fields and "diameter_spread" in fields
    base = load_scene(ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml")
    assert nonzero_spreads(base.monolayer) == []
    spread = replace(base.monolayer, stiffness_spread=0.2, diameter_spread=0.05)
    assert nonzero_spreads(spread) == [("contact.stiffness_spread", 0.2),
                                       ("sphere.diameter_spread", 0.05)]
    assert nonzero_spreads(replace(base.monolayer, diameter_spread=0.05)) == [
        ("sphere.diameter_spread", 0.05)]
