"""The record correction: a trace-made dataset's lines moved to the likelihood's lines by a
parametric bootstrap of the extraction.

Why
---
A damped-sinusoid fit of a line that is not a damped sinusoid (a spread-broadened sphere
line: nearly Gaussian, its envelope not exponential) reports an estimator-defined centre and
width. Measured on ``silica-spread-five-periods`` at its SNR (docs/fit.md, "The centre at
the chain's SNR") the extracted sphere line lies 0.2 to 0.9 MHz above the likelihood's
``|<Z>|^2`` line at 2 to 8 um, the same sign at every truth, and that offset is the whole
chain's bias of w (+1.15 %); the stated sigmas of those lines are 2 to 3 times their scatter
over noise draws. No closed form tried predicts the offset (it depends on the record's noise
model, the window and the lines kept), so it is measured where it applies: on records
simulated at the fitted parameters.

What
----
Given a fit of trace-made peaks y_i (sigmas s_i, widths Gamma_i with sigmas t_i) and its
least-squares optimum theta_0, :func:`record_corrected_peaks`:

1. simulates M datasets at theta_0 exactly as the data were made
   (:func:`monofit.studies.synth_traces.peaks_through_traces`: the scene's lab traces at its
   grating periods, its default trace settings, M independent noise seeds; the extraction's
   defaults from each trace's settling time);
2. matches each line i of the data to the nearest line of each simulated dataset at the same
   wavenumber (within max(Gamma_i / 2, 5 s_i)), taking only the datasets that kept as many
   lines at that wavenumber as the data did (all of them where fewer than two did): the
   extraction's line of a trace depends on the lines it keeps beside it (at 20 um on the
   spread chain scene the sphere line's scatter is 0.9 of its sigma when the count toggles
   between draws, 0.4-0.5 elsewhere). That gives n_i <= M copies (y_im, Gamma_im, s_im,
   t_im) of what the extraction reports for that line at theta_0;
3. takes the line's offset from the likelihood's line f_b(theta_0) of its branch b (the
   least squares' assignment) and the FWHM's from the modelled FWHM 2 h_b(theta_0):
   d_i = mean_m y_im - f_b, e_i = mean_m Gamma_im - 2 h_b, and moves the data:
   y_i - d_i, Gamma_i - e_i;
4. rescales the sigmas to the scatter the extraction shows, line by line: the ratio
   rho_i = var_m(y_im) / mean_m s_im^2 of its n_i - 1 degrees of freedom, moderated towards
   the dataset's pooled ratio rho_0 (sum of the squares over sum of (n_i - 1) mean s_im^2)
   with :data:`MODERATION_DOF` prior degrees of freedom (Smyth's moderated variance, Stat.
   Appl. Genet. Mol. Biol. 3, 3, 2004): rho_i' = (d_0 rho_0 + (n_i - 1) rho_i) / (d_0 +
   n_i - 1), the ratio of scatter to sigma differing from line to line (0.4 to 0.9 on the
   spread chain scene); and, since d_i is an average of n_i noisy copies,
   s_i' = sqrt(rho_i') s_i sqrt(1 + 1 / n_i) (likewise t_i' from the widths).

The moved lines then stand for the likelihood's lines with Gaussian errors of the stated
sigmas: the likelihood's shape-misfit term (which widens spread lines for the same offset
it cannot predict) is off for them (:func:`record_corrected`).

This is the bootstrap's bias correction (Efron and Tibshirani 1993, ch. 10) at the
peaks. The offsets hardly depend on where they are taken (0.02 MHz in the centres between
theta_0 and the truth on a realisation of the spread chain scene), but the extraction's
lines respond less to the parameters than the likelihood's do, so one correction at
theta_0 leaves a fraction of the first fit's error (16-32 % of it in w on two
realisations): the whole-chain study corrects again at the new optimum with the same seeds
(:func:`monofit.studies.calibration.study_fit`). It holds as far as the trace simulator is
the measurement: on measured traces the correction is only as good as the scene's
``[measurement]`` and lab settings describe the instrument. Measured on the spread chain
(docs/reports.md, "With the record correction") it removes the bias of w but its intervals
are too narrow: the extraction's errors of these lines are heteroscedastic and
heavy-tailed, beyond what M copies a line resolve.

Cost: M times the simulation and extraction of the scene's traces (about 1.5 s a trace),
plus a fit, per correction.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..errors import FitError, InputError
from ..extraction import ExtractionWarning
from ..formats.peaks import Peaks
from ..formats.scene import Scene
from ..inference.likelihood import PeakLikelihood
from ..inference.params import RECORD_CORRECTED_NOTE, FitProblem, record_corrected
from ..inference.walkoff import record_walkoff_width_m
from .synth_traces import made_through_traces, peaks_through_traces

__all__ = ["MODERATION_DOF", "RECORD_CORRECTED_NOTE", "RecordCorrection",
           "record_corrected", "record_corrected_peaks"]

#: The prior degrees of freedom d_0 of each line's ratio of scatter to stated sigma: the
#: weight of the dataset's pooled ratio against the line's own copies (module docstring).
MODERATION_DOF = 4.0


@dataclass(frozen=True)
class RecordCorrection:
    """What :func:`record_corrected_peaks` did.

    Attributes
    ----------
    peaks : Peaks
        The moved peaks (frequencies, widths, their sigmas; a note says how).
    offset_Hz, fwhm_offset_Hz : ndarray, shape (n_peaks,)
        d_i and e_i (0 where a line was not corrected).
    matched : ndarray of int, shape (n_peaks,)
        n_i, the simulated datasets that have the line.
    sigma_ratio, fwhm_sigma_ratio : ndarray, shape (n_peaks,)
        The moderated ratios sqrt(rho_i') each line's sigmas were multiplied by (before
        sqrt(1 + 1 / n_i)); 1 where a line was not corrected.
    draws : int
        M.
    """

    peaks: Peaks
    offset_Hz: np.ndarray
    fwhm_offset_Hz: np.ndarray
    matched: np.ndarray
    sigma_ratio: np.ndarray
    fwhm_sigma_ratio: np.ndarray
    draws: int


def _moderated_ratio(squares: np.ndarray, variance: np.ndarray,
                     dof: np.ndarray) -> np.ndarray:
    """Per line, the moderated ratio sqrt(rho_i') of the copies' scatter to their stated
    sigma (module docstring, step 4): `squares` the sums of squared deviations from each
    line's mean, `variance` the mean stated variance, `dof` n_i - 1 (all > 0)."""
    pooled = float(np.sum(squares)) / float(np.sum(dof * variance))
    own = squares / (dof * variance)
    return np.sqrt((MODERATION_DOF * pooled + dof * own) / (MODERATION_DOF + dof))


def _model_lines(problem: FitProblem, peaks: Peaks, scene: Scene, u: np.ndarray):
    """The likelihood's line centres and modelled FWHMs (Hz), shape (n_peaks, n_max), at
    sampling-space point `u` (the record's widths: walk-off, spread; no shape misfit)."""
    likelihood = PeakLikelihood(problem, peaks, visibility=scene.visibility,
                                walkoff_width_m=record_walkoff_width_m(scene.measurement))
    terms = likelihood.terms(np.asarray(u, dtype=float)[None, :])
    return terms.f_model_Hz[0], 2.0 * terms.halfwidth_model_Hz[0]


def _line_counts(k: np.ndarray, at: np.ndarray) -> np.ndarray:
    """How many of the wavenumbers `k` equal each of `at` (lines kept in that trace)."""
    return np.array([np.sum(np.isclose(k, value, rtol=1e-9, atol=0.0)) for value in at])


def _copies(peaks: Peaks, simulated: list[Peaks]) -> np.ndarray:
    """Per data line and simulated dataset (n_peaks, M, 4): the nearest simulated line at the
    same wavenumber within max(FWHM / 2, 5 sigma) of it, (f, FWHM, sigma, FWHM sigma); NaN
    where that dataset has none. One simulated line serves at most one data line (the
    nearest). Only datasets that kept as many lines at that wavenumber as the data serve
    a line, unless fewer than two did (then every dataset does)."""
    k = np.asarray(peaks.k_rad_per_m, dtype=float)
    counts = _line_counts(k, k)
    same_count = np.array([_line_counts(np.asarray(other.k_rad_per_m, float), k) == counts
                           for other in simulated])            # (M, n_peaks)
    out = _nearest(peaks, simulated)
    enough = same_count.sum(axis=0) >= 2
    out[~same_count.T & enough[:, None]] = np.nan
    return out


def _nearest(peaks: Peaks, simulated: list[Peaks]) -> np.ndarray:
    """:func:`_copies` without the condition on the line count."""
    n = len(peaks.f_Hz)
    out = np.full((n, len(simulated), 4), np.nan)
    k = np.asarray(peaks.k_rad_per_m, dtype=float)
    f = np.asarray(peaks.f_Hz, dtype=float)
    reach = np.maximum(0.5 * np.asarray(peaks.fwhm_Hz, dtype=float),
                       5.0 * np.asarray(peaks.sigma_Hz, dtype=float))
    for m, other in enumerate(simulated):
        k_m = np.asarray(other.k_rad_per_m, dtype=float)
        f_m = np.asarray(other.f_Hz, dtype=float)
        taken: dict[int, tuple[float, int]] = {}
        for i in range(n):
            same = np.flatnonzero(np.isclose(k_m, k[i], rtol=1e-9, atol=0.0))
            if same.size == 0:
                continue
            j = int(same[np.argmin(np.abs(f_m[same] - f[i]))])
            gap = abs(f_m[j] - f[i])
            if gap > reach[i] or (j in taken and taken[j][0] <= gap):
                continue
            if j in taken:
                out[taken[j][1], m] = np.nan
            taken[j] = (gap, i)
            out[i, m] = (f_m[j], other.fwhm_Hz[j], other.sigma_Hz[j], other.fwhm_sigma_Hz[j])
    return out


def record_corrected_peaks(peaks: Peaks, scene: Scene, problem: FitProblem,
                           optimum: Mapping[str, float], assignment: np.ndarray,
                           truth_scene, draws: int = 4, seed: int = 0) -> RecordCorrection:
    """`peaks` moved to the likelihood's lines by M = `draws` simulated datasets at the
    optimum (module docstring).

    Parameters
    ----------
    peaks : Peaks
        Trace-made peaks with sigmas and widths (:func:`monofit.studies.synth_traces.
        peaks_through_traces`).
    scene : Scene
        The scene they were fitted with (its ``[measurement]`` makes the traces).
    problem : FitProblem
        The fit's problem (its free parameters name `optimum`'s).
    optimum : mapping of str to float
        The least squares' optimum, every free parameter in its unit.
    assignment : array of int, shape (n_peaks,)
        The least squares' branch of each peak (-1: none; the line is left as it is).
    truth_scene : callable
        ``truth_scene(scene, problem, values) -> Scene``: the scene whose traces the
        parameters `values` make (:func:`monofit.studies.chain_calibration.
        chain_truth_scene`).
    draws : int
        M >= 2 (the scatter needs two copies).
    seed : int
        Seeds the M noise streams (``SeedSequence(seed).spawn(M)``).

    Raises
    ------
    InputError
        `draws` < 2; the peaks are not trace-made or have no sigmas or widths; already
        corrected.
    FitError
        No line of the data is found twice in the simulated datasets on a branch.
    """
    if isinstance(draws, bool) or not isinstance(draws, (int, np.integer)) or draws < 2:
        raise InputError(f"the record correction needs at least 2 simulated datasets, got "
                         f"draws = {draws!r}")
    if not made_through_traces(peaks) and peaks.origin != "measured":
        raise InputError("the record correction applies to peaks extracted from records "
                         "(trace-made or measured), not to peaks made on the branches")
    if peaks.sigma_Hz is None or peaks.fwhm_Hz is None or peaks.fwhm_sigma_Hz is None:
        raise InputError("the record correction needs the peaks' sigma_Hz, fwhm_Hz and "
                         "fwhm_sigma_Hz columns (an extraction gives them)")
    if record_corrected(peaks):
        raise InputError("these peaks are already record-corrected")
    made = truth_scene(scene, problem, dict(optimum))
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(int(seed)).spawn(draws)]
    with warnings.catch_warnings():  # (the simulated datasets' lines are only averaged)
        warnings.simplefilter("ignore", ExtractionWarning)
        simulated = [peaks_through_traces(made, seed=s)[0] for s in seeds]
    copies = _copies(peaks, simulated)
    u = np.array([p.to_u(optimum[p.name]) for p in problem.free])
    f_model, fwhm_model = _model_lines(problem, peaks, scene, u)

    n = len(peaks.f_Hz)
    assignment = np.asarray(assignment, dtype=int)
    matched = np.sum(np.isfinite(copies[:, :, 0]), axis=1)
    usable = (matched >= 2) & (assignment >= 0) & (assignment < f_model.shape[1])
    rows = np.arange(n)
    branch = np.where(usable, assignment, 0)
    f_b = np.where(usable, f_model[rows, branch], np.nan)
    w_b = np.where(usable, fwhm_model[rows, branch], np.nan)
    usable &= np.isfinite(f_b) & np.isfinite(w_b)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # (all-NaN rows: lines not used)
        mean = np.nanmean(np.where(usable[:, None, None], copies, np.nan), axis=1)
        squares = np.nansum((copies[:, :, :2] - mean[:, None, :2]) ** 2, axis=1)
        variance = np.nanmean(copies[:, :, 2:] ** 2, axis=1)
    dof = np.where(usable, matched - 1, 0).astype(float)
    offset = np.where(usable, mean[:, 0] - f_b, 0.0)
    fwhm_offset = np.where(usable, mean[:, 1] - w_b, 0.0)
    if not usable.any():
        raise FitError(f"the record correction found none of the {n} lines of the data in "
                       f"the {draws} datasets simulated at the optimum (twice or more, on a "
                       "branch): nothing to correct")
    ratio = _moderated_ratio(squares[usable, 0], variance[usable, 0], dof[usable])
    fwhm_ratio = _moderated_ratio(squares[usable, 1], variance[usable, 1], dof[usable])
    sigma_ratio = np.ones(n)
    fwhm_sigma_ratio = np.ones(n)
    sigma_ratio[usable] = ratio
    fwhm_sigma_ratio[usable] = fwhm_ratio
    inflation = np.where(usable, np.sqrt(1.0 + 1.0 / np.maximum(matched, 1)), 1.0)

    f_new = np.asarray(peaks.f_Hz, float) - offset
    fwhm_new = np.asarray(peaks.fwhm_Hz, float) - fwhm_offset
    # a width cannot be moved below zero: such a line keeps its measured width
    narrow = fwhm_new <= 0
    fwhm_new = np.where(narrow, peaks.fwhm_Hz, fwhm_new)
    fwhm_offset = np.where(narrow, 0.0, fwhm_offset)
    note = (f"{RECORD_CORRECTED_NOTE} {int(np.sum(usable))} of {n} lines moved to the "
            f"likelihood's lines by {draws} datasets simulated at the least-squares optimum "
            f"({', '.join(f'{k} = {v:.6g}' for k, v in optimum.items())}); sigmas scaled "
            f"to the simulated scatter (ratios {_ratios(sigma_ratio[usable])} in f, "
            f"{_ratios(fwhm_sigma_ratio[usable])} in FWHM)")
    moved = replace(peaks, f_Hz=f_new, fwhm_Hz=fwhm_new,
                    sigma_Hz=np.asarray(peaks.sigma_Hz, float) * sigma_ratio * inflation,
                    fwhm_sigma_Hz=(np.asarray(peaks.fwhm_sigma_Hz, float) * fwhm_sigma_ratio
                                   * inflation),
                    notes=(*peaks.notes, note))
    return RecordCorrection(moved, offset, fwhm_offset, matched, sigma_ratio,
                            fwhm_sigma_ratio, int(draws))


def _ratios(values: np.ndarray) -> str:
    if values.size == 0:
        return "none"
    low, high = float(np.min(values)), float(np.max(values))
    return f"{low:.2f}" if math.isclose(low, high, rel_tol=5e-3) else f"{low:.2f}-{high:.2f}"
