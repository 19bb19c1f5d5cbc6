"""The shape misfit of spread lines (monofit.inference.spread_widths.spread_shape_misfit):
its closed form and taper; in the likelihood, the widths of peaks fitted to records gain it
and peaks made on the solver's branches do not; and, in the slow run, the offsets of the
extraction on noiseless lab traces lie within two of its stated sds."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.paths import ROOT
from monofit import load_scene
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.spread_widths import (
    GAUSS_FWHM_PER_SD,
    SHAPE_CENTRE_MISFIT,
    SHAPE_TAPER,
    SHAPE_WIDTH_MISFIT,
    spread_gaussian_fwhm,
    spread_shape_misfit,
)

SCENE_FILE = ROOT / "data_synthetic" / "calibration" / "silica-spread-five-periods.toml"


def test_misfit_closed_form_and_taper():
    """sigma_s = s f / 2; full misfit where the Gaussian sd is at least 0.1 sigma_s, linear
    below, 0 without a Gaussian part or a spread; NaN only where the pole is NaN."""
    f = np.array([130e6, 130e6, 130e6, 130e6, 130e6, np.nan])
    s = np.array([0.07, 0.07, 0.07, 0.07, 0.0, 0.07])
    sigma_s = 0.5 * 0.07 * 130e6
    sigma_g = np.array([sigma_s, 0.1 * sigma_s, 0.05 * sigma_s, 0.0, sigma_s, sigma_s])
    centre, fwhm = spread_shape_misfit(s, f, GAUSS_FWHM_PER_SD * sigma_g)
    weight = np.array([1.0, 1.0, 0.5, 0.0, 0.0])
    assert_allclose(centre[:5], SHAPE_CENTRE_MISFIT * sigma_s * weight * (s[:5] > 0),
                    rtol=1e-12, atol=0)
    assert_allclose(fwhm[:5], SHAPE_WIDTH_MISFIT * sigma_s * weight * (s[:5] > 0),
                    rtol=1e-12, atol=0)
    assert np.isnan(centre[5]) and np.isnan(fwhm[5])
    assert SHAPE_TAPER == 0.1


def _peaks_and_problem(records: bool):
    from monofit.studies.calibration import prepare_scene
    from monofit.studies.chain_calibration import _stand_in_peaks

    scene = prepare_scene(load_scene(SCENE_FILE))
    peaks = _stand_in_peaks(scene)
    if not records:
        peaks = dataclasses.replace(peaks, notes=("direct path",))
    return scene, peaks, build_problem(scene, peaks, "elastic-longwave")


def test_record_made_peaks_gain_the_misfit_and_direct_path_peaks_do_not():
    """Same peaks, same parameters: with the through-traces note the frequency and width
    sds gain (c_f sigma)^2 and (c_w sigma)^2 in quadrature, sigma the tapered sigma_s of the
    nearest branch (the stand-in peaks sit at f_N at every k, the mean pole 0.3 to 6 % below
    it); without it the sds are the file's, bit for bit."""
    scene, direct, problem = _peaks_and_problem(records=False)
    _, made, problem_made = _peaks_and_problem(records=True)
    assert problem.names == problem_made.names
    u = np.array([[problem.free[0].to_u(0.063), problem.free[1].to_u(0.07)]])
    plain = PeakLikelihood(problem, direct, visibility=scene.visibility).terms(u)
    record = PeakLikelihood(problem_made, made, visibility=scene.visibility).terms(u)
    assert not PeakLikelihood(problem, direct).from_records
    assert_allclose(plain.width_Hz[0], direct.sigma_Hz, rtol=0, atol=0)
    assert_allclose(plain.fwhm_width_Hz[0], direct.fwhm_sigma_Hz, rtol=0, atol=0)
    extra_f = record.width_Hz[0] ** 2 - plain.width_Hz[0] ** 2
    extra_w = record.fwhm_width_Hz[0] ** 2 - plain.fwhm_width_Hz[0] ** 2
    assert np.all(extra_f > 0)
    assert_allclose(extra_w / extra_f, (SHAPE_WIDTH_MISFIT / SHAPE_CENTRE_MISFIT) ** 2,
                    rtol=1e-9)
    sigma = np.sqrt(extra_f) / SHAPE_CENTRE_MISFIT
    assert_allclose(sigma, 0.5 * 0.07 * direct.f_Hz, rtol=0.06)


@pytest.mark.slow
def test_noiseless_extraction_lies_within_two_stated_misfit_sds():
    """Noiseless lab traces (SNR 1e8) of silica-spread-five-periods at w = 0.063 J/m^2,
    s = 0.07; the extraction with the line count fixed (the sphere line at 2 um; it and the
    Rayleigh-like line at 8 um): the sphere line's centre and FWHM against the likelihood's
    broadened line and Voigt width, each within 2 of the stated sds (measured offsets
    +0.08 / -0.20 and +0.18 / +0.08 sigma_s, sds 0.17 and 0.28 sigma_s)."""
    from monofit.extraction import extract_lines
    from monofit.formats.peaks import Peaks
    from monofit.studies.calibration import prepare_scene
    from monofit.studies.chain_calibration import chain_problem, chain_truth_scene
    from monofit.studies.synth_traces import default_settings, settling_time, trace_at

    scene = prepare_scene(load_scene(SCENE_FILE))
    truth = {"work_of_adhesion_J_m2": 0.063, "stiffness_spread": 0.07}
    made = chain_truth_scene(scene, chain_problem(scene), truth)
    settings = default_settings(made, snr=1e8)
    _, stand_in, _ = _peaks_and_problem(records=True)
    for index, n_lines in ((0, 1), (2, 2)):
        trace = trace_at(made, index, settings, seed=1)
        fit = extract_lines(trace.time_s, trace.signal, max_lines=n_lines,
                            start_s=settling_time(made, trace.k_rad_per_m))
        line = min(fit.lines, key=lambda item: item.f_Hz)
        peaks = Peaks(k_rad_per_m=[trace.k_rad_per_m], f_Hz=[line.f_Hz], sigma_Hz=[1e3],
                      fwhm_Hz=[line.fwhm_Hz], fwhm_sigma_Hz=[1e3], scene=scene.name,
                      notes=stand_in.notes, origin="simulated")
        problem = build_problem(scene, peaks, "elastic-longwave")
        u = np.array([[problem.free[0].to_u(0.063), problem.free[1].to_u(0.07)]])
        terms = PeakLikelihood(problem, peaks, visibility=scene.visibility).terms(u)
        column = int(np.nanargmin(np.abs(terms.f_model_Hz[0, 0] - line.f_Hz)))
        sigma_s = 0.5 * 0.07 * line.f_Hz
        centre_off = (line.f_Hz - terms.f_model_Hz[0, 0, column]) / sigma_s
        width_off = (line.fwhm_Hz - 2 * terms.halfwidth_model_Hz[0, 0, column]) / sigma_s
        assert abs(centre_off) < 2 * SHAPE_CENTRE_MISFIT, (index, centre_off)
        assert abs(width_off) < 2 * SHAPE_WIDTH_MISFIT, (index, width_off)
        assert math.isfinite(spread_gaussian_fwhm(1.0, 0.5)[()])
