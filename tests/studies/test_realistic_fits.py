"""The realistic benchmark scenes' fits of their committed peaks recover every truth inside its
95 % interval (docs/benchmarks-realistic.md, "Fits of the realistic scenes").

Each test fits one scene's committed dataset as ``monofit fit --seed 1`` does and compares
every parameter that has a truth in the peaks' ``# truth:`` lines (the springs, the spread,
the substrate's speeds) with its central 95 % posterior interval. A scene whose fit is known
not to recover its truths is marked ``xfail(strict=True)`` with the measured reason, so that
the test fails the day it starts to pass (and the mark must go) as well as the day a passing
scene stops passing.
"""
import functools

import pytest

import monofit
from monofit.formats.benchmarks import benchmark_files, benchmark_names

#: Scenes whose fit misses a truth on the committed code and datasets, and why (measured:
#: docs/benchmarks-realistic.md).
KNOWN_MISSES = {
    "silica-weak-sphere-springs": (
        "the vertical probe extracts the vertical branch only: K_S (untied sd of ln K_S "
        "0.19) and G_N (2.0) are not identified, and the parameterisation chosen ties K_S "
        "to K_N and G_S to G_N by Mindlin's ratio (0.91, the truth's 0.6); the verdict "
        "names them"),
}


def _cases():
    for name in benchmark_names("realistic"):
        marks = [pytest.mark.slow]
        if name in KNOWN_MISSES:
            marks.append(pytest.mark.xfail(reason=KNOWN_MISSES[name], strict=True))
        yield pytest.param(name, id=name, marks=marks)


def truths_outside(parameters: dict) -> dict[str, tuple[float, float, float]]:
    """name -> (truth, q02.5, q97.5) of each reported parameter whose truth lies outside its
    central 95 % interval."""
    return {name: (entry["truth"], entry["q02.5"], entry["q97.5"])
            for name, entry in parameters.items()
            if entry.get("truth") is not None
            and not entry["q02.5"] <= entry["truth"] <= entry["q97.5"]}


def test_truths_outside_names_only_the_misses():
    parameters = {"a": {"truth": 1.0, "q02.5": 0.9, "q97.5": 1.1},
                  "b": {"truth": 2.0, "q02.5": 0.9, "q97.5": 1.1},
                  "c": {"truth": None, "q02.5": 0.9, "q97.5": 1.1},
                  "d": {"q02.5": 0.9, "q97.5": 1.1}}
    assert truths_outside(parameters) == {"b": (2.0, 0.9, 1.1)}


#: The springs whose stated intervals come from a tie and not from the peaks
#: (docs/benchmarks-realistic.md, "What the peaks identify"), per scene refitted.
NOT_IDENTIFIED = {
    "silica-weak-sphere-springs": ["K_S_N_per_m", "G_N_N_per_m"],
    "silica-isolated-spread": ["K_S_N_per_m"],
    "polystyrene-on-aluminium-glass-240MHz": [],
}


@functools.cache
def _fitted(name):
    scene_file, peaks_file = benchmark_files(name)
    return monofit.fit(peaks_file, scene_file, seed=1).to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(NOT_IDENTIFIED))
def test_the_verdict_names_the_springs_the_peaks_do_not_identify(name):
    document = _fitted(name)
    named = document["identifiability"]["not_identified"]
    assert named == NOT_IDENTIFIED[name]
    if named:
        assert document["verdict"]["status"] != "ok"
        assert document["identifiability"]["warning"] in document["verdict"]["warnings"]


@pytest.mark.parametrize("name", list(_cases()))
def test_realistic_fit_recovers_every_truth(name):
    parameters = _fitted(name)["parameters"]
    with_truth = [n for n, entry in parameters.items() if entry.get("truth") is not None]
    assert with_truth, f"{name}: no reported parameter has a truth"
    assert not truths_outside(parameters), (name, truths_outside(parameters))
