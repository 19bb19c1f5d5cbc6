"""Scenes, their ``[fit]`` tables and peaks files pickle (a process pool or a dask task
takes them): each equals its original after a round trip and stays as read-only as it was
(its mappings MappingProxyType, its arrays not writeable)."""
import dataclasses
import pickle
from types import MappingProxyType

import numpy as np
import pytest

from monofit.formats.benchmarks import benchmark_files, benchmark_names
from monofit.formats.parameters import FitConfig, ParameterConfig, PriorConfig
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene

pytestmark = pytest.mark.filterwarnings("ignore:the top layer")
NAMES = benchmark_names(None)


def round_trip(value, protocol=pickle.HIGHEST_PROTOCOL):
    return pickle.loads(pickle.dumps(value, protocol=protocol))


def assert_read_only(record):
    for name, value in vars(record).items():
        if isinstance(value, np.ndarray):
            assert not value.flags.writeable, name
            with pytest.raises(ValueError):
                value[...] = value
    for name in ("contact", "parameters", "truth"):
        if hasattr(record, name):
            mapping = getattr(record, name)
            assert isinstance(mapping, MappingProxyType), name
            with pytest.raises(TypeError):
                mapping["new"] = 1.0


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("protocol", [2, pickle.HIGHEST_PROTOCOL])
def test_every_shipped_scene_survives_a_round_trip(name, protocol):
    scene = load_scene(benchmark_files(name)[0])
    copy = round_trip(scene, protocol)
    assert copy == scene and copy is not scene
    assert copy.monolayer == scene.monolayer and copy.fit == scene.fit
    assert dict(copy.contact) == dict(scene.contact)
    assert_read_only(copy)
    if scene.measurement is not None:
        assert copy.measurement == scene.measurement
        assert_read_only(copy.measurement)
    if scene.fit is not None:
        assert_read_only(copy.fit)


@pytest.mark.parametrize("name", NAMES)
def test_every_committed_peaks_file_survives_a_round_trip(name):
    peaks = read_peaks(benchmark_files(name)[1])
    copy = round_trip(peaks)
    assert copy == peaks
    assert copy.source == peaks.source and copy.origin == peaks.origin
    assert_read_only(copy)


def test_a_fit_table_with_parameters_and_priors_survives_a_round_trip():
    config = FitConfig(parameterisation="stiffness", jitter=True, seed=7,
                       parameters=MappingProxyType({
        "K_N": ParameterConfig("K_N", value=900.0, min=100.0, max=5000.0,
                               prior=PriorConfig("normal", loc=1000.0, scale=50.0)),
        "K_S": ParameterConfig("K_S", fixed=True, value=600.0)}))
    copy = round_trip(config)
    assert copy == config
    assert copy.parameters["K_N"].prior == config.parameters["K_N"].prior
    assert_read_only(copy)


def test_a_changed_copy_is_not_equal():
    """The equality the round trip is tested with sees a change in any field: an array
    element of the measurement, a contact value, a fit setting."""
    scene = load_scene(benchmark_files("silica-isolated")[0])
    k = np.array(scene.measurement.k_rad_per_m)
    k[-1] *= 1.0 + 1e-15
    changed = [
        dataclasses.replace(scene, measurement=dataclasses.replace(scene.measurement,
                                                                   k_rad_per_m=k)),
        dataclasses.replace(scene, contact=MappingProxyType(
            {**scene.contact, "work_of_adhesion_J_m2": 0.0700001})),
        dataclasses.replace(scene, fit=FitConfig(n_starts=5)),
    ]
    for other in changed:
        assert round_trip(other) != scene
        assert round_trip(other) == other


def test_a_scene_rebuilt_with_a_new_contact_mapping_pickles():
    """A scene edited the way the fit's code edits one (a new MappingProxyType) pickles too."""
    scene = load_scene(benchmark_files("silica-interacting")[0])
    edited = dataclasses.replace(scene, contact=MappingProxyType(dict(scene.contact)))
    assert round_trip(edited) == scene
