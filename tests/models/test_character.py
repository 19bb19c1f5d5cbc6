"""Branch character from mode amplitudes (monofit.models.character), checked against an
independent route: a branch named by a resonance at one end runs into that resonance's
frequency, nearer it than to any other (monofit.models.resonances, the paper's closed
forms), a Rayleigh-like end lies on the Rayleigh line c_R k / 2 pi."""
import math

import numpy as np
import pytest

from helpers.paths import ROOT
from monofit import load_scene
from monofit.models import resonances, solve
from monofit.models.character import CHARACTERS, branch_name, mode_character

SCENES = ROOT / "data_synthetic" / "scenes"
_RESONANCE_KEY = {"N": "f_N_Hz", "HR": "f_HR_Hz", "RH": "f_RH_Hz"}


def test_dominant_share_names_a_mode_and_nan_has_none():
    modes = np.array([[0.8, 0.5, 0.1, 0.2, 0.1],   # substrate 0.89
                      [0.1, 0.1, 0.1, 0.98, 0.1],  # vertical
                      [0.1, 0.0, 0.9, 0.1, 0.4],   # horizontal
                      [0.1, 0.0, 0.4, 0.1, 0.9j],  # rotation (complex, leaky)
                      [np.nan] * 5])
    assert list(mode_character(modes)) == ["Rayleigh-like", "N", "HR", "RH", ""]
    assert branch_name(modes[:4]) == "Rayleigh-like \u2192 RH"
    assert branch_name(modes[1:2]) == "N"
    with pytest.raises(ValueError, match="no finite mode"):
        branch_name(modes[4:])


@pytest.mark.parametrize("scene, expected", [
    ("silica-isolated", ["Rayleigh-like \u2192 N", "N \u2192 RH", "RH \u2192 Rayleigh-like"]),
    ("silica-interacting", ["Rayleigh-like \u2192 HR", "HR \u2192 N", "N \u2192 RH",
                            "RH \u2192 Rayleigh-like"]),
])
def test_branch_ends_named_by_character_meet_the_named_resonance(scene, expected):
    monolayer = load_scene(SCENES / f"{scene}.toml").monolayer
    k = np.linspace(1e4, 1.2e6, 300)
    dispersion = solve(monolayer, k, "elastic-longwave")
    marks = resonances(monolayer)
    names = []
    for b in range(dispersion.modes.shape[1]):
        f = dispersion.f_Hz[:, b]
        present = np.flatnonzero(np.isfinite(f))
        if not present.size:
            continue
        name = branch_name(dispersion.modes[:, b])
        names.append(name)
        ends = name.split(" \u2192 ")
        for end, i in zip((ends[0], ends[-1]), (present[0], present[-1])):
            assert end in CHARACTERS
            if end == "Rayleigh-like":  # on the Rayleigh line within 5 %
                rayleigh = marks["c_R_m_per_s"] * k[i] / (2 * math.pi)
                assert abs(f[i] / rayleigh - 1) < 0.05, (b, end, f[i], rayleigh)
            else:  # the nearest resonance, within 8 % (the k -> 0 end is pushed off it)
                nearest = min((key for key in _RESONANCE_KEY.values() if marks[key] > 0),
                              key=lambda key: abs(f[i] - marks[key]))
                assert nearest == _RESONANCE_KEY[end], (b, end, f[i], nearest)
                assert abs(f[i] / marks[nearest] - 1) < 0.08, (b, end, f[i])
    assert names == expected
