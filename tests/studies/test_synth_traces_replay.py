"""One trace of a scene's dataset regenerated alone (trace_at) is the dataset's, bit for bit;
made_through_traces tells a through-traces dataset from a direct one."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from monofit.errors import InputError
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.peaks import Peaks
from monofit.formats.scene import load_scene
from monofit.studies.synth import synthesize
from monofit.studies.synth_traces import (
    THROUGH_TRACES_NOTE,
    default_settings,
    made_through_traces,
    synthesize_traces,
    trace_at,
)

WAVELENGTHS = np.array([3e-6, 5e-6, 8e-6])


@pytest.fixture(scope="module")
def scene():
    scene = load_scene(SCENES_DIR / "silica-isolated.toml")
    measurement = dataclasses.replace(scene.measurement, wavelengths_m=WAVELENGTHS,
                                      k_rad_per_m=2 * math.pi / WAVELENGTHS)
    return dataclasses.replace(scene, measurement=measurement)


@pytest.mark.parametrize("seed", [11])
def test_trace_at_is_the_datasets_trace(scene, seed):
    # Records of different lengths (a fixed record would hide a wrong count of draws).
    settings = default_settings(scene)
    traces = synthesize_traces(scene, settings, seed=seed)
    assert len({len(t.signal) for t in traces}) == len(traces)
    for index in (2, 0):
        alone = trace_at(scene, index, settings, seed=seed)
        np.testing.assert_array_equal(alone.time_s, traces[index].time_s)
        np.testing.assert_array_equal(alone.signal, traces[index].signal)
        assert (alone.wavelength_m, alone.k_rad_per_m) == (traces[index].wavelength_m,
                                                           traces[index].k_rad_per_m)


@pytest.mark.parametrize("index", [-1, 3, 1.0, True])
def test_trace_at_refuses_a_period_the_scene_does_not_have(scene, index):
    with pytest.raises(InputError, match="index"):
        trace_at(scene, index)


def test_made_through_traces_reads_the_writers_note(scene):
    direct = synthesize(scene)
    assert not made_through_traces(direct)
    note = f"peaks of scene file x.toml {THROUGH_TRACES_NOTE} (monofit synth-all: ...)"
    assert made_through_traces(dataclasses.replace(direct, notes=(*direct.notes, note)))
    # the marker alone, in another note, is not the writer's
    other = Peaks(k_rad_per_m=[1e6], f_Hz=[1e8], notes=(f"not {THROUGH_TRACES_NOTE} (x)",))
    assert not made_through_traces(other)
