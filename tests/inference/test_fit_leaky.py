"""Least squares on peaks above the shear line, with and without measured widths."""
import numpy as np
import pytest

from helpers.fitcases import leaky_case
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem


@pytest.mark.long
@pytest.mark.parametrize("with_fwhm", [True, pytest.param(False, marks=pytest.mark.slow)])
def test_leaky_peaks_fit_recovers_truth(tmp_path, with_fwhm):
    """Isolated silica at 20-100 um (the vertical resonance above c_T k, the
    horizontal-rotational one leaky too): K_N and K_S within 3 standard errors, every peak
    on a branch, the leaky ones on leaky branches (Im f > 0). (This seed once started a
    Newton iteration exactly on the branch point c_L k: a division by zero, now a step.)"""
    scene, peaks = leaky_case(tmp_path, np.random.default_rng(200), with_fwhm=with_fwhm)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    result = least_squares(like, np.random.default_rng(0), n_candidates=64, n_starts=2)
    assert result.success
    for name in problem.names:
        error = result.stderr[name]
        assert error is not None and 0 < error < 0.02 * peaks.truth[name], name
        assert abs(result.values[name] - peaks.truth[name]) < 3 * error, name
    assert np.all(result.assignment >= 0)
    terms = like.terms(result.u[None, :])
    above = like.above_shear_line
    half = terms.halfwidth_model_Hz[0, np.arange(len(peaks)), result.assignment]
    assert np.all(half[above] > 0) and np.all(half[~above] == 0)
