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

5. gives the moved lines the law their sigmas are estimated with (a
   :class:`monofit.formats.peaks.RecordModel` the moved peaks carry): each line's centre
   and FWHM are jointly Student-t about the likelihood's, with nu_i = n_i - 1 degrees of
   freedom (the predictive of a value whose scatter n_i copies estimate), their scales the
   moved sigmas, their correlation r the copies' centre-FWHM correlation pooled over the
   lines (:func:`_pooled_correlation`).

Step 5 is measured, not assumed. At 16 truths of the spread chain scene (87 lines, M = 6,
the correction taken at the truth) the data's lines sit (y_i - mean_m y_im) / s_i' from
their copies with E z^2 = 1.52 in the centres and 1.82 in the FWHMs (a normal law's 1;
kurtosis 5.3 in the centres), which a normal law covers 68 % / 91 % (centres) and
54 % / 82 % (FWHMs) of the time and t with n_i - 1 degrees of freedom 71 % / 97 % and
61 % / 97 %: the moderated ratio is no better known than n_i - 1 copies know it (the lines'
ratios differ: 0.16 to 0.86 at one truth), so the moderation's prior degrees of freedom
are not counted (Smyth's t has d_0 + n_i - 1: 71 % / 94 %, 56 % / 92 %). The centre and
FWHM errors of a line are correlated (0.34 over those lines), those of different lines not
significantly (0.09 +- 0.07).

The moved lines stand for the likelihood's lines: its shape-misfit term (which widens
spread lines for the same offset it cannot predict) is off for them
(:func:`record_corrected`).

This is the bootstrap's bias correction (Efron and Tibshirani 1993, ch. 10) at the
peaks, with the error law of a parametric bootstrap's few copies. The offsets hardly
depend on where they are taken (0.02 MHz in the centres between theta_0 and the truth on a
realisation of the spread chain scene), but one correction at theta_0 leaves a fraction of
the first fit's error (16-32 % of it in w on two realisations): the whole-chain study
corrects again at the new optimum with the same seeds
(:func:`monofit.studies.calibration.study_fit`). It holds as far as the trace simulator is
the measurement: on measured traces the correction is only as good as the scene's
``[measurement]`` and lab settings describe the instrument. Measured on the spread chain
(docs/reports.md, "With the record correction") it removes the bias of w and calibrates the
spread, while w's intervals stay some 1.2 times too narrow (95 % coverage 0.899).

The extraction's response
-------------------------
With `steps` (``monofit calibrate --record-slopes``) the correction also measures how the
extraction's lines follow the parameters: M datasets more per free parameter j, simulated
with the same seeds at theta_0 + delta_j e_j (common random numbers), each copy paired with
its own seed's copy at theta_0 (:func:`_paired`); the slope of line i is
D_ij = (mean_m (y_im(theta_0 + delta_j) - y_im(theta_0)) - (f_b(theta_0 + delta_j) -
f_b(theta_0))) / delta_j, what the extraction's line moves beyond the likelihood's, and
the likelihood compares the data moved by sum_j D_ij (theta_j - theta_0j) with its lines
(:meth:`monofit.inference.likelihood.PeakLikelihood.data_lines`), so that its posterior
width follows the extraction's response G_ij = 1 + D_ij / J_ij (J_ij the likelihood's
slope). Measured on realisations 2 and 10 of the spread chain: G = 0.96-1.07 in w (one
line 1.6), 0.4-0.9 in the spread on realisation 10 (0.4-2.3 on 2, whose lines hardly move
with it): w's response is the likelihood's, so the slopes are no remedy for w's intervals.

Cost: M times the simulation and extraction of the scene's traces (about 1.5 s a trace),
plus a fit, per correction; M times more per free parameter with the slopes.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..errors import FitError, InputError
from ..extraction import ExtractionWarning
from ..formats.peaks import Peaks, RecordModel
from ..formats.scene import Scene
from ..inference.likelihood import PeakLikelihood
from ..inference.params import RECORD_CORRECTED_NOTE, FitProblem, record_corrected
from .synth_traces import made_through_traces, peaks_through_traces

__all__ = ["MAX_CORRELATION", "MODERATION_DOF", "RECORD_CORRECTED_NOTE", "RecordCorrection",
           "record_corrected", "record_corrected_peaks"]

#: The prior degrees of freedom d_0 of each line's ratio of scatter to stated sigma: the
#: weight of the dataset's pooled ratio against the line's own copies (module docstring).
MODERATION_DOF = 4.0
#: The largest size of r, the centre-FWHM correlation the moved lines get (a pooled estimate
#: from a few copies; +-1 would make a line's two errors one).
MAX_CORRELATION = 0.9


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
    model : RecordModel
        How the likelihood compares the moved lines (the moved peaks carry it): each
        corrected line's Student-t degrees of freedom n_i - 1 (``inf``: a line left alone),
        the pooled centre-FWHM correlation (0 for a line left alone or whose width was not
        moved) and, with `steps`, the extraction's response beyond the likelihood's, D.
    response : dict of str to ndarray, shape (n_peaks,)
        With `steps`: per parameter, each line's G = 1 + D_ij / J_ij (J_ij the likelihood's
        slope of the line's branch), NaN where the line has no slope or its branch does not
        move by a tenth of its sigma over the step.
    """

    peaks: Peaks
    offset_Hz: np.ndarray
    fwhm_offset_Hz: np.ndarray
    matched: np.ndarray
    sigma_ratio: np.ndarray
    fwhm_sigma_ratio: np.ndarray
    draws: int
    model: RecordModel
    response: dict | None = None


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
    likelihood = PeakLikelihood.of_scene(problem, peaks, scene)
    terms = likelihood.terms(np.asarray(u, dtype=float)[None, :])
    return terms.f_model_Hz[0], 2.0 * terms.halfwidth_model_Hz[0]


def _pooled_correlation(copies: np.ndarray, mean: np.ndarray) -> float:
    """The correlation of the copies' centre and FWHM deviations from their line's means,
    each line's deviations in units of their own RMS, pooled over the lines (`copies`
    (n_lines, M, 4) with NaN where a dataset has no copy, `mean` (n_lines, 4)); clipped to
    +-:data:`MAX_CORRELATION`, 0 without two copies of any line."""
    d_f = copies[:, :, 0] - mean[:, None, 0]
    d_w = copies[:, :, 1] - mean[:, None, 1]
    have = np.isfinite(d_f) & np.isfinite(d_w)
    d_f, d_w = np.where(have, d_f, 0.0), np.where(have, d_w, 0.0)
    scale_f = np.sqrt(np.sum(d_f**2, axis=1))
    scale_w = np.sqrt(np.sum(d_w**2, axis=1))
    lines = (np.sum(have, axis=1) >= 2) & (scale_f > 0) & (scale_w > 0)
    if not lines.any():
        return 0.0
    dof = np.sum(have[lines], axis=1) - 1.0
    per_line = (np.sum(d_f[lines] * d_w[lines], axis=1)
                / (scale_f[lines] * scale_w[lines]))
    r = float(np.sum(dof * per_line) / np.sum(dof))
    return float(np.clip(r, -MAX_CORRELATION, MAX_CORRELATION))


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


def _reach(peaks: Peaks) -> np.ndarray:
    """How far (Hz) from each data line a simulated line may lie and still be its copy:
    max(FWHM / 2, 5 sigma)."""
    return np.maximum(0.5 * np.asarray(peaks.fwhm_Hz, dtype=float),
                      5.0 * np.asarray(peaks.sigma_Hz, dtype=float))


def _nearest(peaks: Peaks, simulated: list[Peaks]) -> np.ndarray:
    """:func:`_copies` without the condition on the line count."""
    n = len(peaks.f_Hz)
    out = np.full((n, len(simulated), 4), np.nan)
    k = np.asarray(peaks.k_rad_per_m, dtype=float)
    f = np.asarray(peaks.f_Hz, dtype=float)
    reach = _reach(peaks)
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


def _paired(base: np.ndarray, base_sets: list[Peaks], shifted: list[Peaks], k: np.ndarray,
            shift: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Per data line and seed (n_peaks, M, 2): the line (f, FWHM) of the dataset simulated
    at the stepped parameters with the same seed nearest to that seed's copy `base` moved
    by the likelihood's `shift` of the line, within `reach`, where that dataset kept as
    many lines at the wavenumber as the seed's dataset at theta_0 did; NaN elsewhere."""
    out = np.full(base.shape[:2] + (2,), np.nan)
    for m, (before, after) in enumerate(zip(base_sets, shifted)):
        k_b = np.asarray(before.k_rad_per_m, float)
        k_a = np.asarray(after.k_rad_per_m, float)
        f_a = np.asarray(after.f_Hz, float)
        same_count = _line_counts(k_a, k) == _line_counts(k_b, k)
        for i in np.flatnonzero(np.isfinite(base[:, m, 0]) & same_count):
            here = np.flatnonzero(np.isclose(k_a, k[i], rtol=1e-9, atol=0.0))
            if here.size == 0:
                continue
            target = base[i, m, 0] + shift[i]
            j = int(here[np.argmin(np.abs(f_a[here] - target))])
            if abs(f_a[j] - target) <= reach[i]:
                out[i, m] = (f_a[j], after.fwhm_Hz[j])
    return out


def _stepped(parameter, value: float, step: float) -> float:
    """`value` + `step`, or `value` - `step` where that leaves the prior's bounds."""
    low, high = parameter.u_bounds
    up = value + step
    return up if low <= parameter.to_u(up) <= high else value - step


def record_corrected_peaks(peaks: Peaks, scene: Scene, problem: FitProblem,
                           optimum: Mapping[str, float], assignment: np.ndarray,
                           truth_scene, draws: int = 4, seed: int = 0,
                           steps: Mapping[str, float] | None = None) -> RecordCorrection:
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
    steps : mapping of str to float, or None
        With a step delta_j > 0 (its unit) per free parameter: the extraction's response
        is measured too (module docstring, "The extraction's response"), by M datasets
        simulated with the same seeds at theta_0 + delta_j e_j for each j (at
        theta_0 - delta_j e_j where that leaves the prior), and the moved peaks carry it as
        the slopes of their :class:`monofit.formats.peaks.RecordModel`. None: offsets
        only.

    Raises
    ------
    InputError
        `draws` < 2; the peaks are not trace-made or have no sigmas or widths; already
        corrected; a step is not positive and finite or names no free parameter.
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
    free = {p.name: p for p in problem.free}
    for name, step in (steps or {}).items():
        if name not in free:
            raise InputError(f"record-correction step for {name!r}: not a free parameter "
                             f"(free: {', '.join(free)})")
        if not (math.isfinite(step) and step > 0):
            raise InputError(f"record-correction step for {name!r} must be positive and "
                             f"finite, got {step!r}")
    seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(int(seed)).spawn(draws)]

    def simulate(values):
        made = truth_scene(scene, problem, dict(values))
        with warnings.catch_warnings():  # (the simulated datasets' lines are only averaged)
            warnings.simplefilter("ignore", ExtractionWarning)
            return [peaks_through_traces(made, seed=s)[0] for s in seeds]

    simulated = simulate(optimum)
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
    sigma_new = np.asarray(peaks.sigma_Hz, float) * sigma_ratio * inflation
    dof = np.where(usable, np.maximum(matched - 1, 1), np.inf).astype(float)
    pooled_r = _pooled_correlation(copies[usable], mean[usable])
    correlation = np.where(usable & ~narrow, pooled_r, 0.0)
    slopes: tuple = ()
    response = None
    slope_note = ""
    if steps:
        k = np.asarray(peaks.k_rad_per_m, dtype=float)
        reach = _reach(peaks)
        f_slope, fwhm_slope, response, reference = {}, {}, {}, {}
        for name, parameter in free.items():
            if name not in steps:
                continue
            at = dict(optimum)
            at[name] = _stepped(parameter, float(optimum[name]), float(steps[name]))
            delta = at[name] - float(optimum[name])
            u_at = np.array([p.to_u(at[p.name]) for p in problem.free])
            f_at, fwhm_at = _model_lines(problem, peaks, scene, u_at)
            shift = np.where(usable, f_at[rows, branch] - f_b, 0.0)
            shift_fwhm = np.where(usable, fwhm_at[rows, branch] - w_b, 0.0)
            pairs = _paired(copies, simulated, simulate(at), k, shift, reach)
            moved_f = pairs[:, :, 0] - copies[:, :, 0]
            moved_fwhm = pairs[:, :, 1] - copies[:, :, 1]
            counted = np.sum(np.isfinite(moved_f), axis=1)
            sloped = usable & (counted >= 2) & np.isfinite(shift) & np.isfinite(shift_fwhm)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # (rows without pairs)
                d_f = (np.nanmean(moved_f, axis=1) - shift) / delta
                d_fwhm = (np.nanmean(moved_fwhm, axis=1) - shift_fwhm) / delta
            f_slope[name] = np.where(sloped, d_f, 0.0)
            fwhm_slope[name] = np.where(sloped & ~narrow, d_fwhm, 0.0)
            reference[name] = float(optimum[name])
            with np.errstate(invalid="ignore", divide="ignore"):
                felt = sloped & (np.abs(shift) >= 0.1 * sigma_new)
                response[name] = np.where(felt, 1.0 + f_slope[name] * delta / shift, np.nan)
        slopes = (reference, f_slope, fwhm_slope)
        slope_note = "; " + "; ".join(
            f"response to {name} (step {steps[name]:.3g}) "
            f"{_ratios(response[name][np.isfinite(response[name])])} of the likelihood's"
            for name in f_slope)
    model = RecordModel(dof, correlation, *slopes)
    note = (f"{RECORD_CORRECTED_NOTE} {int(np.sum(usable))} of {n} lines moved to the "
            f"likelihood's lines by {draws} datasets simulated at the least-squares optimum "
            f"({', '.join(f'{k} = {v:.6g}' for k, v in optimum.items())}); sigmas scaled "
            f"to the simulated scatter (ratios {_ratios(sigma_ratio[usable])} in f, "
            f"{_ratios(fwhm_sigma_ratio[usable])} in FWHM), Student-t with n - 1 degrees "
            f"of freedom, centre and FWHM correlated by {pooled_r:+.2f}{slope_note}")
    moved = replace(peaks, f_Hz=f_new, fwhm_Hz=fwhm_new, sigma_Hz=sigma_new,
                    fwhm_sigma_Hz=(np.asarray(peaks.fwhm_sigma_Hz, float) * fwhm_sigma_ratio
                                   * inflation),
                    notes=(*peaks.notes, note), record_model=model)
    return RecordCorrection(moved, offset, fwhm_offset, matched, sigma_ratio,
                            fwhm_sigma_ratio, int(draws), model, response)


def _ratios(values: np.ndarray) -> str:
    if values.size == 0:
        return "none"
    low, high = float(np.min(values)), float(np.max(values))
    return f"{low:.2f}" if math.isclose(low, high, rel_tol=5e-3) else f"{low:.2f}-{high:.2f}"
