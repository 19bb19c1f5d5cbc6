"""One table of which spreads each consumer models (monofit.formats.spreads), checked
against the rule written out here case by case, and each consumer refusing through it."""
import itertools
import warnings
from dataclasses import replace

import numpy as np
import pytest

from helpers.paths import ROOT
from monofit import InputError, load_scene
from monofit.formats.spreads import SPREAD_SUPPORT, nonzero_spreads, refuse_spreads
from monofit.models import Layer, Material, Monolayer

SILICA = Material(2200.0, 73e9, 0.17)
ALUMINIUM = Material(2700.0, 70e9, 0.35)
SCENES = ROOT / "data_synthetic" / "scenes"

#: The rule, written out: (consumer, spread, interacting, coated) -> refused. The loader
#: takes either spread of isolated spheres on any substrate; the fit either spread of
#: isolated spheres on a bare half-space (a diameter spread as its equivalent stiffness
#: spread); synthetic peaks none.
def _refused(consumer, spread, interacting, coated):
    if consumer == "scene":
        return interacting
    if consumer == "fit":
        return interacting or coated
    return True  # synth


def _monolayer(spread, interacting, coated):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # film thinner than the contact radius
        base = Monolayer(SILICA, SILICA, 1e-6, 1e-12, 1e3, 1e3,
                         *((1e2, 1e2) if interacting else (0.0, 0.0)),
                         layers=(Layer(1e-7, ALUMINIUM),) if coated else ())
        return replace(base, **{spread: 0.1})


CASES = list(itertools.product(SPREAD_SUPPORT, ("stiffness_spread", "diameter_spread"),
                               (False, True), (False, True)))


@pytest.mark.parametrize(("consumer", "spread", "interacting", "coated"), CASES)
def test_each_consumer_refuses_exactly_what_the_rule_says(consumer, spread, interacting,
                                                          coated):
    monolayer = _monolayer(spread, interacting, coated)
    key = dict(contact="contact.stiffness_spread", sphere="sphere.diameter_spread")
    dotted = key["contact" if spread == "stiffness_spread" else "sphere"]
    if _refused(consumer, spread, interacting, coated):
        with pytest.raises(InputError) as info:
            refuse_spreads(consumer, monolayer, "s.toml")
        message = str(info.value)
        assert message.startswith(f"s.toml: {dotted} = 0.1: ") and "\n" not in message
        assert "{" not in message  # every reason formatted
    else:
        refuse_spreads(consumer, monolayer, "s.toml")  # modelled: no error


def test_zero_spreads_pass_every_consumer():
    plain = _monolayer("stiffness_spread", True, True)
    plain = replace(plain, stiffness_spread=0.0)
    for consumer in SPREAD_SUPPORT:
        refuse_spreads(consumer, plain, "s.toml")
    assert nonzero_spreads(plain) == []


def test_a_spread_asked_for_by_the_fit_is_refused_under_its_request_name():
    monolayer = replace(_monolayer("stiffness_spread", False, True), stiffness_spread=0.0)
    with pytest.raises(InputError) as info:
        refuse_spreads("fit", monolayer, "s.toml",
                       asked={"stiffness_spread": "[fit.stiffness_spread]"})
    assert str(info.value) == (
        "s.toml: [fit.stiffness_spread]: the fit models a stiffness spread on a bare "
        "half-space only (no [[substrate.layers]] films); remove it to fit a homogeneous "
        "monolayer")


def test_the_loader_uses_the_scene_flag_not_the_springs(tmp_path):
    """Interacting spheres whose sphere-sphere springs are given as zero are still touching
    spheres to the loader (``monolayer.interacting = true``): their spread is refused."""
    text = (SCENES / "silica-interacting.toml").read_text("utf-8")
    text = text.replace("[contact]\n", "[contact]\nstiffness_spread = 0.1\nG_N_N_per_m = 0.0\n"
                        "G_S_N_per_m = 0.0\n", 1)
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=r"contact.stiffness_spread = 0.1: scenes take a "
                                         r"spread for isolated spheres only"):
        load_scene(path)


def test_the_fit_refuses_a_spread_on_a_coated_substrate_through_the_table(tmp_path):
    from monofit.inference.params import build_problem
    from monofit.studies.synth import synthesize

    text = (SCENES / "polystyrene-on-aluminium-glass.toml").read_text("utf-8")
    plain_path = tmp_path / "plain.toml"
    plain_path.write_text(text, encoding="utf-8")
    peaks = synthesize(load_scene(plain_path), seed=1)
    path = tmp_path / "spread.toml"
    path.write_text(text.replace("[contact]\n", "[contact]\nstiffness_spread = 0.1\n", 1),
                    encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        scene = load_scene(path)
    assert scene.monolayer.stiffness_spread == 0.1 and scene.monolayer.layers
    peaks = replace(peaks, fwhm_Hz=np.full(len(peaks), 1e6))
    with pytest.raises(InputError) as info:
        build_problem(scene, peaks, "elastic-full")
    assert str(info.value) == (
        f"{path}: contact.stiffness_spread = 0.1: the fit models a stiffness spread on a "
        "bare half-space only (no [[substrate.layers]] films); remove it to fit a "
        "homogeneous monolayer")
