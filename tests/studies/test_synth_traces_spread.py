"""synth-traces of a disordered monolayer: the spread reaches the simulated trace."""
import dataclasses
import math

import numpy as np
import pytest

from helpers.paths import ROOT
from monofit import load_scene
from monofit.extraction import extract_lines
from monofit.studies.synth_traces import default_settings, simulate_trace


@pytest.mark.slow
def test_a_stiffness_spread_broadens_the_sphere_line_of_the_trace():
    # silica-isolated at 6 um: the vertical sphere line (130 MHz) is bound and loss-free, its
    # width in the trace only the record's; a spread of 0.1 in ln K gives it a half width of
    # about 8 MHz (models.broadened_line: 127.5 + 8.2i MHz).
    scene = load_scene(ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml")
    spread = dataclasses.replace(
        scene, monolayer=dataclasses.replace(scene.monolayer, stiffness_spread=0.1))
    k = 2 * math.pi / 6e-6
    settings = default_settings(scene)
    widths = {}
    for label, case in (("plain", scene), ("spread", spread)):
        trace = simulate_trace(case, k, settings, np.random.default_rng(5))
        lines = extract_lines(trace.time_s, trace.signal, max_lines=6,
                              background="exponential").lines
        near = [line for line in lines if abs(line.f_Hz - 130e6) < 20e6]
        assert near, label
        widths[label] = max(line.fwhm_Hz for line in near)
    assert widths["plain"] < 2e6
    assert widths["spread"] > 8e6
