"""The likelihood of dispersion peaks, and the posterior the sampler explores.

Each peak i is a frequency f_i (Hz) at a wavenumber k_i. With the model's branches
f_b(k_i; theta) (Hz, b = 0, 1, ... ascending; a branch the model does not have at k_i is
NaN and takes no part), the density of f_i is the mixture

    p(f_i | theta) = (1 - eps) p_branch(f_i) + eps / W,

* an outlier term: a fraction ``eps`` (``outlier_fraction``) of peaks lie on no branch and
  are spread uniformly over the frequency window [f_lo, f_hi] of width W: the measured
  range of the peaks widened by 10 % of itself on either side (clipped at 0 Hz);
* a peak with a branch label b_i (``branch`` column >= 0) lies on that branch:
  p_branch = N(f_i; f_{b_i}, s_i), zero if the model has no branch b_i at k_i;
* a peak without a label comes from one of the branches the probe can see at its
  wavenumber, which is marginalised over:

      p_branch = sum_b w_b N(f_i; f_b, s_i) / sum_b w_b,

  w_b in [0, 1] the branch's detectability, a smooth function of its visibility weight v_b
  (`monofit.inference.visibility`, the rule and detection threshold t of the scene's
  ``[measurement]``, default "vertical" and 0.1),

      w_b = (1 + t^2) v_b^2 / (v_b^2 + t^2),

  1 for a branch whose motion is all vertical, 1/2 at the threshold, 0 for a branch with
  no vertical motion. The weights are normalised over the branches at the wavenumber, so
  that a peak is one draw from the visible branches: a branch the probe cannot see takes no
  part, and a parameter set that puts two visible branches where one peak is seen gains
  nothing by it (each gets half the weight) while it loses at the other branches. Without
  this, an invisible horizontal-rotational branch could be moved onto a visible branch's
  peaks to double their density (seen on the weak-coupling scene, K_S 3x off). Near an
  avoided crossing the two nearby branches share the peak smoothly (the sum is smooth in
  theta). With ``visibility=None`` every branch has w_b = 1.

The width s_i is the peak's ``sigma_Hz`` with the jitter added in quadrature,
s_i^2 = sigma_i^2 + jitter^2, or the jitter alone when the peaks have no ``sigma_Hz``.
Sums run in log space (log-sum-exp), so that far-off branches underflow to -inf and never
to NaN. A forward solve that fails (:class:`monofit.models.DispersionError`) gives ln L = -inf for
that parameter set only; such events are counted (:attr:`PeakLikelihood.n_failures`).

Peaks above the shear line
--------------------------
A peak at f_i > c_T k_i / 2 pi (c_T the substrate's shear wave speed) lies where the
elastic models have no bound branch: there the modes radiate into the substrate and are
poles at complex frequency (`monofit.models.solve` with ``leaky=True``). At every
wavenumber with such a peak (:attr:`PeakLikelihood.leaky_k`; elastic models and
``stitched``, on the bare or film-coated half-space) the forward call is the leaky solve,
which returns the bound branches and the leaky ones together, f_b = Re f_b + i Im f_b (Hz),
Im f_b >= 0 the half width at half maximum (0 for a bound branch on lossless contacts).
Re f_b is the line frequency in N(f_i; Re f_b, s_i); the detectability is w_b = (as above,
with v_b from the moduli of the complex amplitudes) x g_b, g_b = 1 / (1 + (Q_min / Q_b)^4)
the line detectability of its quality factor Q_b = Re f_b / (2 Im f_b), Q_min = 3
(`monofit.inference.visibility.line_detectability`; g = 1 for a bound line). Wavenumbers
without such a peak keep the bound solve, so that without peaks above c_T k the likelihood
is the one above, bit for bit. ``leaky=True`` solves leaky at every wavenumber,
``leaky=False`` never.

Measured widths
---------------
With the peaks file's ``fwhm_Hz`` column (Gamma_i, the measured full width at half maximum)
a peak is the pair (f_i, Gamma_i), and its density the same mixture over the joint density:

    p(f_i, Gamma_i | theta) = (1 - eps) sum_b pi_b N(f_i; Re f_b, s_i) N(Gamma_i; 2 Im f_b, t_i)
                              + eps / W * 1 / (2 h f_i),

pi_b the branch weights above (w_b / sum w_b, or the label). A line on branch b has the
model's full width 2 Im f_b: from the radiation for a leaky branch; from the contact loss
factor alone for a bound one (0 without it, then solved leaky at every wavenumber with a
measured width, to have it). t_i is ``fwhm_sigma_Hz``, or without it 2 s_i: for a damped
sinusoid A exp((i omega - gamma) t) the signal is analytic in omega + i gamma, so the
Fisher information of omega and gamma is the same (Cauchy-Riemann) and the Cramer-Rao
bounds are equal; the FWHM being 2 gamma / 2 pi, its uncertainty is twice that of the line
frequency. An outlier's width is spread uniformly over [0, 2 h f_i], h = 1/2 the largest
half width over frequency the leaky solve searches (`monofit.models.leaky.DEFAULT_WIDTH`):
the broadest line still a peak. Both densities carry 1/Hz^2, so that q_i below does not
depend on units. Without the column the factor is absent (the likelihood above).

Widths of a finite-spot record
------------------------------
With finite pump and probe spots (``walkoff_width_m`` w, from the scene's ``[measurement]``,
:func:`monofit.inference.walkoff.record_walkoff_width_m`) the record averages the plane-wave
signal over the spots' Gaussian spectrum of wavenumbers, so that each line also decays as
exp(-(v_g t / w)^2), v_g = d Re omega_b / d k its group velocity (walk-off out of the probe;
:mod:`monofit.inference.walkoff` derives it). The modelled FWHM of branch b is then not
2 Im f_b but the Voigt width

    Gamma_b = 0.5346 f_L + sqrt(0.2166 f_L^2 + f_G^2),   f_L = 2 Im f_b,
    f_G = 2 sqrt(ln 2) abs(v_g) / (pi w),

in N(Gamma_i; Gamma_b, t_i). v_g is a forward difference of the roots over a relative step
:data:`GROUP_VELOCITY_STEP` in k (a second solve, warm-started from the first), each branch
paired with the nearest root at k (1 + h). The line's frequency is unchanged: Re f_b (the
envelope is real, centred on t = 0). The sample's own width 2 Im f_b is what the spread and
the loss make; the walk-off is the measurement's, known from the spots.

A stiffness spread
------------------
With ``stiffness_spread`` among the parameters (isolated spheres on a bare half-space,
:mod:`monofit.inference.params`) the branches are solved for the mean sphere as above, and
each branch's (Re f_b, Im f_b) is then replaced by its line in the ensemble-averaged
response: the peak of ``|Z|^2`` and its half width found from that pole
(:func:`monofit.models.broadening.broadened_lines`). A branch the averaged response shows no
separate peak for (a loss-free bound line, a line merged with a neighbour near an avoided
crossing) keeps the mean sphere's pole. The width a record shows is not the ``|Z|^2``
width, which keeps the dispersive part of the averaged amplitude (15 % wider at s_K = 0.07,
loss factor 0.03; 21 % loss-free): the record's line is the transform of its real envelope
exp(-2 pi L t - 2 pi^2 sigma^2 t^2), a Voigt profile, as for the walk-off. So the broadened
half width h and the mean pole's L give the spread's Gaussian, sigma from h = sqrt(2) sigma
x_h(L / (sqrt(2) sigma)) (:mod:`monofit.inference.spread_widths`), and the modelled FWHM is
the Voigt width of f_L = 2 L and f_G = 2 sqrt(2 ln 2) sigma, with the walk-off's Gaussian
added in quadrature where the record has spots (a line no wider than its pole, h <= L, keeps
2 h). It enters as any modelled width, the Gaussian N(Gamma_i; Gamma_b, t_i) above; the
detectability keeps the pole's quality factor.

A record's damped-sinusoid fit of a spread line (not a pole) reports neither the ``|Z|^2``
peak nor the Voigt width exactly: its centre and FWHM are the exponential nearest the
record's line over the fitted window, and the probe mixes the substrate's and the sphere
tops' displacements. Measured on noiseless lab traces, the misfit is up to 0.3 sigma_s in
the centre and 0.7 sigma_s in the FWHM, sigma_s = s Re f / 2 the spheres' frequency sd
(:mod:`monofit.inference.spread_widths`, "The shape misfit"). For peaks fitted to records
(trace-made, :func:`monofit.inference.params.made_from_a_response`, or ``origin =
measured``) each peak's s_i and t_i therefore gain, in quadrature, the misfit sds
c_f sigma_s and c_w sigma_s (c_f = 0.17, c_w = 0.28, the measured RMS; tapered to 0 on
lines the spread hardly broadens) of the branch nearest it in frequency. Peaks made on the
solver's branches (the direct path) have no misfit and no such term, nor do record-corrected
peaks (:mod:`monofit.studies.record_correction`: their lines were moved to the likelihood's
lines by records simulated at the fit, which measures the misfit instead of widening for it).

Bulk-wave lines
---------------
With ``bulk_line_fraction`` among the parameters (measured or trace-made peaks,
:mod:`monofit.inference.params`) a peak may also be one of the arrivals at the half-space's
shear and longitudinal speeds, f_T = c_T k / 2 pi and f_L = c_L k / 2 pi (the branch points
of the response, :mod:`monofit.models.bulk_lines`; films make none). They are a third term of
the mixture,

    p(f_i | theta) = (1 - eps - lambda) p_branch(f_i) + lambda p_bulk(f_i) + eps / W,
    p_bulk(f_i) = 1/2 sum_{j = T, L} N(f_i; f_j (1 + delta_j), sqrt(s_i^2 + (r_j f_j)^2)),

lambda the ``bulk_line_fraction``, c_T and c_L the substrate's (its nuisance parameters where
they are free, so that the lines constrain them). The arrival's phase is exactly that of
f_j; its fitted frequency moves by the interference with the lines nearby inside its short
effective record, measured on noiseless traces of the benchmark scenes made from the
response: the offset delta_j and the scatter r_j are :data:`BULK_LINE_OFFSET` and
:data:`BULK_LINE_SCATTER`. Its amplitude falls as t^(-3/2), so the width a damped sinusoid
finds is the record's, not the sample's: with measured widths the bulk term's width
density is the outlier's, uniform on [0, 2 h f_i]. The two lines are the last two columns
of :attr:`PeakTerms.f_model_Hz` (after the branches, padded to the same number of
columns for every parameter set), with the peak's own measured half width as their model
width (so a width residual of a bulk line is zero); a labelled peak is on its branch, not
on a bulk line. Without the parameter (peaks on the solver's branches, or
``bulk_line_fraction`` held at 0) the likelihood is the one above, bit for bit.

Record-corrected lines
----------------------
Peaks that carry a :class:`monofit.formats.peaks.RecordModel` (a record correction's,
:mod:`monofit.studies.record_correction`) replace, line by line, the normal law of the
branch term by the law their sigmas are known with: with nu_i finite the centre's and the
FWHM's standardised errors (z, z_w) are jointly Student-t with nu_i degrees of freedom and
correlation r_i,

    ln p = ln Gamma((nu + 2) / 2) - ln Gamma(nu / 2) - ln(nu pi s_i t_i) - ln(1 - r^2) / 2
           - (nu + 2) / 2 ln(1 + Q / nu),   Q = (z^2 - 2 r z z_w + z_w^2) / (1 - r^2),

(two independent Student-t's where the model gives no correlations, one on z alone without
measured widths; the bivariate normal where nu_i is infinite), and with slopes the data are
moved by sum_j D_ij (theta_j - theta_0j) before they are compared with the branches and the
bulk lines (:meth:`PeakLikelihood.data_lines`).
Without a record model the likelihood is the one above.

The per-peak posterior probability of the outlier term, q_i = (eps / W) / p(f_i | theta),
and of each branch, tell which peaks no branch explains (q_i > 0.5: flagged in the result)
and fix the branch assignment for the least-squares refinement
(:mod:`monofit.inference.least_squares`).
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln

from ..formats.scene import DEFAULT_DETECTION_THRESHOLD, DEFAULT_VISIBILITY
from ..models import DispersionError, follow_batch, solve_batch, solve_batch_substrates
from ..models.broadening import broadened_lines_of_sets
from ..models.bulk_lines import BULK_LINES
from ..models.leaky import DEFAULT_WIDTH
from ..models.names import LEAKY_MODELS
from .params import FitProblem, made_from_a_response, record_corrected
from .spread_widths import spread_gaussian_fwhm, spread_shape_misfit
from .visibility import line_detectability, visibility_weight
from .walkoff import record_walkoff_width_m, voigt_fwhm, walkoff_fwhm

__all__ = ["BULK_LINE_OFFSET", "BULK_LINE_SCATTER", "LogPosterior", "PeakLikelihood",
           "PeakTerms", "WINDOW_MARGIN", "has_leaky_branches", "peaks_above_shear_line"]

logger = logging.getLogger(__name__)

#: The outlier window is the peaks' frequency range widened by this fraction of itself on
#: either side.
WINDOW_MARGIN = 0.1
_LN_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
#: An outlier's FWHM is uniform on [0, OUTLIER_FWHM_RANGE f_i] (module docstring).
OUTLIER_FWHM_RANGE = 2.0 * DEFAULT_WIDTH
#: delta_j of each bulk line (:data:`monofit.models.bulk_lines.BULK_LINES` order: shear,
#: longitudinal): the relative offset of the extracted line from c_j k / 2 pi. A damped
#: sinusoid fitted to the t^(-3/2) arrival lands between the two exponentials that a
#: noiseless record splits it into: measured on noiseless traces of silica-leaky (SNR 1e6,
#: 12 periods, 20-100 um), +0.05 % (narrow) and +0.5 % (broad) about c_T k, -0.1 % and
#: -0.4 % about c_L k (docs/fit.md, "Bulk-wave lines").
BULK_LINE_OFFSET = (0.003, -0.0025)
#: Relative step in k of the forward difference that gives each branch's group velocity
#: d Re omega / d k for the walk-off width (its truncation error, omega'' k h / 2 relative to
#: v_g, and its rounding, 1e-15 / h of the solver's roots, both below 1e-9 of v_g away from
#: an avoided crossing).
GROUP_VELOCITY_STEP = 1e-5
#: r_j: the relative scatter of the extracted line about c_j k / 2 pi (1 + delta_j): the
#: half range of the two exponentials above.
BULK_LINE_SCATTER = (0.0025, 0.0015)


def has_leaky_branches(model: str, monolayer=None) -> bool:
    """Whether `model` (on `monolayer`, if given) has leaky branches above c_T k: the elastic
    models and ``stitched``, on the bare half-space and on films alike (the leaky solve
    condenses the films on the half-space's leaky sheet, `monofit.models.leaky`)."""
    return model in LEAKY_MODELS


def peaks_above_shear_line(k_rad_per_m, f_Hz, monolayer) -> np.ndarray:
    """Boolean, shape (n_peaks,): f_i > c_T k_i / 2 pi, c_T the substrate's shear speed."""
    line = monolayer.substrate.c_T * np.asarray(k_rad_per_m, float) / (2.0 * math.pi)
    return np.asarray(f_Hz, float) > line


@dataclass(frozen=True)
class PeakTerms:
    """Per-peak pieces of the likelihood at a batch of parameter sets.

    Attributes
    ----------
    log_likelihood : ndarray, shape (n_sets,)
        ln L (-inf where the solver failed).
    log_density : ndarray, shape (n_sets, n_peaks)
        ln p(f_i | theta) of each peak.
    outlier_probability : ndarray, shape (n_sets, n_peaks)
        Posterior probability q_i that peak i belongs to the outlier term.
    branch_probability : ndarray, shape (n_sets, n_peaks, n_max)
        Posterior probability that peak i lies on branch b (rows sum to 1 - q_i).
    f_model_Hz : ndarray, shape (n_sets, n_peaks, n_max)
        Model branches at each peak's wavenumber (Hz), NaN-padded; for a leaky branch its
        real part, the line frequency.
    width_Hz : ndarray, shape (n_sets, n_peaks)
        s_i (Hz), the noise width each peak is compared with.
    halfwidth_model_Hz : ndarray, shape (n_sets, n_peaks, n_max)
        Half the FWHM the record is predicted to show for each branch (Hz): Im f_b (0 for a
        bound one on lossless contacts), or with a walk-off width half the Voigt FWHM of
        2 Im f_b and the walk-off Gaussian, and with a spread half the Voigt FWHM of the
        mean pole's Lorentzian and the spread's (and walk-off's) Gaussian (module
        docstring); NaN-padded like `f_model_Hz`.
    fwhm_width_Hz : ndarray, shape (n_sets, n_peaks), or None
        t_i (Hz), the width each measured FWHM is compared with; None without ``fwhm_Hz``.
    ok : ndarray of bool, shape (n_sets,)
        False where the forward solve failed.
    bulk_line_probability : ndarray, shape (n_sets, n_peaks), or None
        Posterior probability that peak i is a bulk-wave line (the last two columns of
        `branch_probability`); None without the bulk-line term.
    bulk_line_width_Hz : ndarray, shape (n_sets, n_peaks, 2), or None
        The frequency width sqrt(s_i^2 + (r_j f_j)^2) (Hz) each peak is compared with on
        each bulk line; None without the bulk-line term.
    """

    log_likelihood: np.ndarray
    log_density: np.ndarray
    outlier_probability: np.ndarray
    branch_probability: np.ndarray
    f_model_Hz: np.ndarray
    width_Hz: np.ndarray
    ok: np.ndarray
    halfwidth_model_Hz: np.ndarray | None = None
    fwhm_width_Hz: np.ndarray | None = None
    bulk_line_probability: np.ndarray | None = None
    bulk_line_width_Hz: np.ndarray | None = None

    def assigned_width_Hz(self, column: np.ndarray, index: int = 0) -> np.ndarray:
        """The frequency width (Hz), shape (n_peaks,), of each peak on its `column` of
        `f_model_Hz` in parameter set `index`: :attr:`width_Hz`, or on a bulk line its
        :attr:`bulk_line_width_Hz`."""
        width = self.width_Hz[index]
        if self.bulk_line_width_Hz is None:
            return width
        bulk = np.asarray(column) - (self.f_model_Hz.shape[-1] - len(BULK_LINES))
        on_line = bulk >= 0
        rows = np.arange(width.shape[0])
        return np.where(on_line, self.bulk_line_width_Hz[index, rows, np.clip(bulk, 0, None)],
                        width)


class PeakLikelihood:
    """ln L of a set of peaks for many parameter sets at once (module docstring).

    Parameters
    ----------
    problem : FitProblem
        Parameters, parameterisation, monolayer and model.
    peaks : monofit.formats.peaks.Peaks
    verify : bool
        Passed to :func:`monofit.models.solve_batch` (the Wittrick-Williams root count).
    visibility : tuple (rule, threshold) or None
        Visibility rule and detection threshold behind the branch weights w_b (module
        docstring); None weighs every branch alike (bar the line detectability of broad
        leaky lines).
    leaky : bool or None
        Where the forward call includes the leaky branches: None (default) at the
        wavenumbers with a peak above c_T k (and, with measured widths on lossy contacts,
        everywhere), if the model has leaky branches, c_T each parameter set's (its
        ``substrate_c_T_m_per_s`` where that is a parameter); True at every wavenumber
        (ValueError if the model has none); False nowhere (today's bound branches only).
    walkoff_width_m : float or None
        w (m) of the record's walk-off envelope exp(-(v_g t / w)^2)
        (:func:`monofit.inference.walkoff.record_walkoff_width_m`): with measured widths,
        each branch's modelled FWHM is then the Voigt width of its Lorentzian 2 Im f_b and
        its walk-off Gaussian (module docstring, "Widths of a finite-spot record"). None
        (default): infinite spots, the modelled FWHM is 2 Im f_b.

    Attributes
    ----------
    window_Hz : tuple of float
        (f_lo, f_hi) of the outlier term (Hz).
    n_calls, n_sets : int
        Batched calls made, and parameter sets evaluated in them.
    n_failures : int
        Parameter sets whose forward solve raised :class:`monofit.models.DispersionError`.
    time_s : float
        Wall time spent in calls (s).
    leaky_k : ndarray of bool, shape (n_k_unique,)
        Wavenumbers (of :attr:`k_unique`) solved with the leaky branches.
    above_shear_line : ndarray of bool, shape (n_peaks,)
        Peaks with f_i > c_T k_i / 2 pi, c_T the problem's monolayer's (the nominal one
        where the substrate's speeds are parameters; each set's own decides its solve).
    n_velocity_gaps : int
        Branches whose group velocity could not be paired at k (1 + h) (no branch there):
        given no walk-off width.
    """

    def __init__(self, problem: FitProblem, peaks, *, verify: bool = True,
                 visibility: tuple[str, float] | None = (DEFAULT_VISIBILITY,
                                                          DEFAULT_DETECTION_THRESHOLD),
                 leaky: bool | None = None, walkoff_width_m: float | None = None) -> None:
        if walkoff_width_m is not None and not (math.isfinite(walkoff_width_m)
                                                and walkoff_width_m > 0):
            raise ValueError(f"`walkoff_width_m` must be positive and finite, got "
                             f"{walkoff_width_m!r}")
        self.problem = problem
        self.peaks = peaks
        self.verify = verify
        self.visibility = visibility
        self.k_unique, self.k_index = np.unique(peaks.k_rad_per_m, return_inverse=True)
        self.f = np.asarray(peaks.f_Hz, dtype=float)
        self.sigma = None if peaks.sigma_Hz is None else np.asarray(peaks.sigma_Hz, float)
        self.fwhm = None if peaks.fwhm_Hz is None else np.asarray(peaks.fwhm_Hz, float)
        #: The peaks were fitted to records (trace-made or measured): a spread line's
        #: centre and width then carry the shape misfit (module docstring, "A stiffness
        #: spread"), unless a record correction moved them to the likelihood's lines.
        self.from_records = ((made_from_a_response(peaks)
                              or getattr(peaks, "origin", None) == "measured")
                             and not record_corrected(peaks))
        #: The record correction's model of its lines (None: the peaks as they are).
        self.record_model = getattr(peaks, "record_model", None)
        #: Each peak's Student-t degrees of freedom (inf: normal), or None (all normal).
        self.t_dof = None
        if self.record_model is not None and np.isfinite(self.record_model.dof).any():
            self.t_dof = np.asarray(self.record_model.dof, dtype=float)
        self.fwhm_sigma = (None if peaks.fwhm_sigma_Hz is None
                           else np.asarray(peaks.fwhm_sigma_Hz, float))
        self.above_shear_line = peaks_above_shear_line(peaks.k_rad_per_m, peaks.f_Hz,
                                                       problem.monolayer)
        self._leaky_option = leaky
        self.leaky_k = self._leaky_wavenumbers(leaky)
        #: w (m) of the walk-off widths, None without measured widths or finite spots.
        self.walkoff_width_m = None if self.fwhm is None else walkoff_width_m
        self.n_velocity_gaps = 0
        self.label = np.asarray(peaks.branch, dtype=np.int64)
        self.labelled = self.label >= 0
        f_min, f_max = float(self.f.min()), float(self.f.max())
        spread = f_max - f_min if f_max > f_min else f_max
        self.window_Hz = (max(0.0, f_min - WINDOW_MARGIN * spread),
                          f_max + WINDOW_MARGIN * spread)
        self.ln_window = math.log(self.window_Hz[1] - self.window_Hz[0])
        self.n_calls = 0
        self.n_sets = 0
        self.n_failures = 0
        self.first_failure: str | None = None
        self.time_s = 0.0
        self.bulk_lines = _has_bulk_line_term(problem)
        omega = self._solve(problem.start_u[None, :])[0][0]
        #: Columns of the branches in f_model_Hz before the bulk lines (grows if needed).
        self.n_branch_columns = omega.shape[-1]
        if not np.isfinite(omega).any():
            raise DispersionError(
                "the forward model failed (or has no branch at any measured wavenumber) "
                f"at the starting parameters: {self.first_failure or 'no real branch'}"
            )
        self.reset_counters()

    def _leaky_wavenumbers(self, leaky: bool | None, monolayer=None) -> np.ndarray:
        """Which of :attr:`k_unique` are solved leaky (the class's `leaky`), the shear line
        that of `monolayer` (default the problem's)."""
        model = self.problem.model
        if monolayer is None:
            monolayer = self.problem.monolayer
        n_k = len(self.k_unique)
        if leaky is False:
            return np.zeros(n_k, bool)
        possible = self._has_leaky(monolayer)
        if leaky is True:
            if not possible:
                raise ValueError(f"`leaky=True`: the model {model!r} (on this substrate) has "
                                 "no leaky branches; use an elastic model or stitched")
            return np.ones(n_k, bool)
        if leaky is not None:
            raise ValueError(f"`leaky` must be None, True or False, got {leaky!r}")
        if not possible:
            if self.above_shear_line.any():
                logger.info("%d peaks lie above c_T k, but the model %r has no leaky "
                            "branches: they are compared with its real branches",
                            int(self.above_shear_line.sum()), model)
            return np.zeros(n_k, bool)
        if self.fwhm is not None and monolayer.loss_factor > 0:
            return np.ones(n_k, bool)
        above = peaks_above_shear_line(self.peaks.k_rad_per_m, self.f, monolayer)
        mask = np.zeros(n_k, bool)
        np.logical_or.at(mask, self.k_index, above)
        return mask

    def _has_leaky(self, monolayer) -> bool:
        """Whether the model on `monolayer` has leaky branches to solve for."""
        model = self.problem.model
        if model == "stitched" and monolayer.loss_factor > 0:
            return False  # the stitched leaky solve has no lossy rigid-base part
        return has_leaky_branches(model, monolayer)

    def _leaky_mask(self, monolayer) -> np.ndarray:
        """:attr:`leaky_k`, or where the substrate's speeds are parameters and the mask
        follows the shear line (``leaky=None``), that of the parameter set's `monolayer`:
        a peak is above the line of the substrate the branches are solved on."""
        if (self._leaky_option is not None or not self.problem.substrate_names
                or self.leaky_k.all() or not self._has_leaky(monolayer)):
            return self.leaky_k
        return self._leaky_wavenumbers(None, monolayer)

    @property
    def n_peaks(self) -> int:
        return len(self.f)

    def reset_counters(self) -> None:
        """Zero the call, set, failure and time counters."""
        self.n_calls = self.n_sets = self.n_failures = 0
        self.time_s = 0.0

    # ------------------------------------------------------------------ forward model

    def _solve(self, u: np.ndarray, shift: float = 0.0, guess=None):
        """omega (rad/s), shape (n_sets, n_k_unique, n_max), NaN rows where the solve failed,
        and the detectability w_b of each branch (same shape; None without visibility).

        `shift` h > 0 solves at k (1 + h) instead (the group velocity's forward difference),
        with the roots `guess` at k as the warm start, and leaves the warm starts of the
        next call alone.
        """
        if self.problem.per_set_monolayer and u.shape[0] > 1:
            batched = self._solve_substrates(u, shift)
            if batched is not None:
                return batched
            return self._solve_each(u, shift, guess)
        values = self.problem.values(u)
        springs = self.problem.springs(values)
        monolayer = self.problem.monolayer_at(values, 0)
        model, k = self.problem.model, self.k_unique * (1.0 + shift)
        want = self.visibility is not None

        leaky_k = self._leaky_mask(monolayer)

        if not shift:
            guess = self._warm_guess(u)

        def one_batch(sp, warm=guess):
            # Leaky solve only where needed (`leaky_k`); the bound one (cheaper) elsewhere.
            out = solve_batch(monolayer, k, model, sp, verify=self.verify, return_modes=want,
                              leaky=leaky_k, warm_start=warm)
            return out if want else (out, None)

        try:
            omega, modes = one_batch(springs)
        except DispersionError:
            # Find which sets fail: solve them one by one.
            rows = []
            for i in range(u.shape[0]):
                try:
                    rows.append(one_batch({name: v[i:i + 1] for name, v in springs.items()},
                                          None if guess is None else guess[i:i + 1]))
                except DispersionError as exc:
                    self.n_failures += 1
                    if self.first_failure is None:
                        self.first_failure = str(exc)
                    logger.debug("forward solve failed at %s: %s",
                                 {n: float(v[i]) for n, v in values.items()}, exc)
                    rows.append(None)
            n_max = max((row[0].shape[-1] for row in rows if row is not None), default=1)
            dtype = complex if leaky_k.any() else float
            omega = np.full((u.shape[0], len(k), n_max), np.nan, dtype=dtype)
            modes = np.full((u.shape[0], len(k), n_max, 5), np.nan, dtype=dtype) if want \
                else None
            for i, row in enumerate(rows):
                if row is not None:
                    n = row[0].shape[-1]
                    omega[i, :, :n] = row[0][0]
                    if want:
                        modes[i, :, :n] = row[1][0]
        if not shift:
            self._remember(u, omega)
        return omega, self._detectability(omega, modes, leaky_k)

    def _detectability(self, omega, modes, leaky_k):
        """The detectability w_b of each branch of `omega` from its `modes` (None without
        visibility), the line detectability where `leaky_k` solved leaky (module
        docstring); None without visibility and leaky wavenumbers."""
        if self.visibility is None:
            if not leaky_k.any():
                return None
            return np.nan_to_num(line_detectability(omega), nan=0.0)
        rule, threshold = self.visibility
        v = visibility_weight(modes.reshape(-1, *modes.shape[2:]), rule).reshape(omega.shape)
        detect = (1 + threshold**2) * v**2 / (v**2 + threshold**2)
        if leaky_k.any():
            detect = detect * line_detectability(omega)
        return np.nan_to_num(detect, nan=0.0)

    #: Warm starts (`monofit.models.solve_batch`) inside `search`: each call's roots are
    #: refined from those of the nearest parameter set (in the sampling space) of the previous
    #: call, the same branches to the refinement's tolerance (4 ulps on (omega / c_T k)^2),
    #: in fewer evaluations. False: every call solved cold.
    warm_start: bool = True
    _previous: tuple | None = None
    _searching: bool = False
    #: Most (new set, previous set, dimension) distances computed to pair them up.
    _WARM_PAIRS = 4_000_000

    def search(self, function, *args, **kwargs):
        """``function(*args, **kwargs)`` as a search over trial points: this likelihood's
        forward calls warm-started (`warm_start`) and without the count check (`verify`),
        both restored after, also on an error.

        The roots are complete by the signs at the ends of the intervals between poles alone
        (`monofit.models.elastic`); the Wittrick-Williams count proves it once more where a
        result is reported. Outside a search every call is solved cold and checked, exactly
        as without warm starts: the reported values (the optimum, its Jacobian, the
        posterior) do not depend on the order of the calls, and a parameter that changes no
        branch changes ln L by exactly nothing (a warm root differs from the cold one by up
        to the refinement's tolerance, noise a finite difference would see).
        """
        verify, searching = self.verify, self._searching
        self.verify, self._searching = False, True
        try:
            return function(*args, **kwargs)
        finally:
            self.verify, self._searching = verify, searching

    def _warm_guess(self, u: np.ndarray):
        """The previous call's omega at the nearest of its sets to each row of `u`, shape
        (n_sets, n_k_unique, n_max), or None (outside a search, no previous call, or warm
        starts off)."""
        if not (self.warm_start and self._searching) or self._previous is None:
            return None
        u_prev, omega_prev = self._previous
        if u_prev.shape[1] != u.shape[1] or omega_prev.shape[1] != len(self.k_unique):
            return None
        stride = max(1, math.ceil(u_prev.shape[0] * u.size / self._WARM_PAIRS))
        u_prev, omega_prev = u_prev[::stride], omega_prev[::stride]
        nearest = np.argmin(np.sum((u[:, None, :] - u_prev[None, :, :]) ** 2, axis=-1), axis=1)
        return omega_prev[nearest]

    def _remember(self, u: np.ndarray, omega: np.ndarray) -> None:
        """Keep this call's parameter sets and branches for the next call's warm start."""
        if self.warm_start:
            self._previous = (np.array(u, dtype=float), omega)

    def _solve_substrates(self, u: np.ndarray, shift: float = 0.0):
        """`_solve` of sets that differ in their substrate's wave speeds, in one vectorised
        solve (`monofit.models.solve_batch_substrates`): the same branches, set by set, as
        `_solve_each`. None where the sets cannot be solved together (films among the
        parameters, a leaky mask that differs between sets) or the solve fails (then
        `_solve_each` finds which set fails)."""
        if self.problem.film_names:
            return None
        values = self.problem.values(u)
        monolayers = self._monolayers(values, u.shape[0])
        masks = [self._leaky_mask(monolayer) for monolayer in monolayers]
        if any(not np.array_equal(mask, masks[0]) for mask in masks[1:]):
            return None
        want = self.visibility is not None
        try:
            out = solve_batch_substrates(
                monolayers, self.k_unique * (1.0 + shift), self.problem.model,
                self.problem.springs(values), verify=self.verify, return_modes=want,
                leaky=masks[0])
        except DispersionError:
            return None
        omega, modes = out if want else (out, None)
        if not shift:
            self._remember(u, omega)
        return omega, self._detectability(omega, modes, masks[0])

    _monolayers_of: tuple = (None, None)

    def _monolayers(self, values, n_sets: int) -> list:
        """The monolayer of each of the `n_sets` sets of `values`
        (`FitProblem.monolayer_at`), kept for the next request of the same substrate and
        film values (the only ones a set's monolayer depends on): one likelihood call asks
        for them up to three times (the solve, the followed poles, the broadened lines)."""
        names = (*self.problem.substrate_names, *self.problem.film_names)
        key = (n_sets, tuple((name, np.asarray(values[name], float).tobytes())
                             for name in names if name in values))
        if self._monolayers_of[0] != key:
            self._monolayers_of = (key, [self.problem.monolayer_at(values, i)
                                         for i in range(n_sets)])
        return self._monolayers_of[1]

    def _solve_each(self, u: np.ndarray, shift: float = 0.0, guess=None):
        """`_solve` one parameter set at a time: each set has its own substrate."""
        parts = [self._solve(u[i:i + 1], shift, None if guess is None else guess[i:i + 1])
                 for i in range(u.shape[0])]
        n_max = max(part[0].shape[-1] for part in parts)
        dtype = complex if any(np.iscomplexobj(part[0]) for part in parts) else float
        omega = np.full((u.shape[0], len(self.k_unique), n_max), np.nan, dtype=dtype)
        detect = None if parts[0][1] is None else np.zeros(omega.shape)
        for i, (om, de) in enumerate(parts):
            omega[i, :, :om.shape[-1]] = om[0]
            if detect is not None:
                detect[i, :, :om.shape[-1]] = de[0]
        return omega, detect

    def _group_velocity(self, u: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """v_g = d Re omega / d k (m/s) of each branch of `omega` (the roots at
        :attr:`k_unique` of the sets `u`), same shape: a forward difference over
        k h, h = :data:`GROUP_VELOCITY_STEP`, each branch paired with the root at k (1 + h)
        nearest in Re omega (the step moves a root by about h omega, far less than the
        distance to the next one); NaN where there is no branch (or none to pair with)."""
        h = GROUP_VELOCITY_STEP
        shifted = self._followed(u, omega, h)
        if shifted is None:
            shifted = self._solve(u, shift=h, guess=omega)[0]
        here = np.real(omega)
        there = np.real(shifted)
        with np.errstate(invalid="ignore"):
            gap = np.abs(here[..., :, None] - there[..., None, :])
        gap = np.where(np.isnan(gap), np.inf, gap)
        nearest = np.argmin(gap, axis=-1)
        paired = np.take_along_axis(there, nearest, axis=-1)
        paired = np.where(np.isfinite(np.take_along_axis(gap, nearest[..., None],
                                                         axis=-1)[..., 0]), paired, np.nan)
        velocity = (paired - here) / (h * self.k_unique[None, :, None])
        gaps = np.isfinite(here) & np.isnan(velocity)
        if gaps.any():
            self.n_velocity_gaps += int(gaps.sum())
            logger.debug("%d branches without a root at k (1 + %g) to pair with: no "
                         "walk-off width", int(gaps.sum()), h)
        return velocity

    #: The walk-off's second solve followed from the first's poles (`_followed`) instead of
    #: solved. Off by default: the followed poles are the solved ones to 1e-12, not bit for
    #: bit, and a whole fit's Nelder-Mead path, and with it the importance draws, moves
    #: with such a difference (docs/benchmarks.md, "A realistic fit with five free
    #: parameters").
    follow_poles: bool = False

    def _followed(self, u: np.ndarray, omega: np.ndarray, h: float):
        """With :attr:`follow_poles`, the branches `omega` at :attr:`k_unique` followed to
        k (1 + h) without a count (`monofit.models.follow_batch`), where every branch is a
        pole of the leaky solve at every wavenumber; None elsewhere, without
        :attr:`follow_poles`, or where a pole is in doubt (then `_solve`). The pairing of
        `_group_velocity` takes each branch's nearest root at k (1 + h): its own
        continuation, which is what a pole followed from it is."""
        if not self.follow_poles or not np.iscomplexobj(omega) or not self.leaky_k.all():
            return None
        values = self.problem.values(u)
        monolayers = self._monolayers(values, u.shape[0])
        if not all(self._leaky_mask(monolayer).all() for monolayer in monolayers):
            return None
        return follow_batch(monolayers, self.k_unique * (1.0 + h), self.problem.model,
                            self.problem.springs(values), omega)

    def _broadened(self, values, omega):
        """The lines of a disordered monolayer, as complex omega = 2 pi (Re f + i Im f), shape
        (n_sets, n_k_unique, n_max): each branch's line of the ensemble-averaged response
        found from the mean sphere's pole `omega` (module docstring, "A stiffness spread"),
        the pole itself where the averaged response shows no separate peak for it."""
        springs = self.problem.springs(values)
        spread = np.broadcast_to(np.asarray(values["stiffness_spread"], float), omega.shape[:1])
        out = omega.astype(complex)
        k = np.broadcast_to(self.k_unique[None, :, None], omega.shape)
        f_pole = out / (2.0 * math.pi)
        have = np.isfinite(f_pole) & (f_pole.real > 0) & (spread != 0)[:, None, None]
        sets = np.flatnonzero(have.any(axis=(1, 2)))
        if sets.size == 0:
            return out
        # Every set's lines in one call (their windows evaluated together).
        at = self._monolayers(values, omega.shape[0])
        monolayers = [dataclasses.replace(
            at[i], stiffness_spread=float(spread[i]),
            **{name: float(value[i]) for name, value in springs.items()}) for i in sets]
        position = np.zeros(omega.shape[0], np.int64)
        position[sets] = np.arange(sets.size)
        where = np.nonzero(have)
        lines = broadened_lines_of_sets(monolayers, position[where[0]], k[have],
                                        f_pole.real[have], self.problem.model,
                                        width_Hz=f_pole.imag[have])
        found = np.isfinite(lines)
        out[tuple(index[found] for index in where)] = 2.0 * math.pi * lines[found]
        return out

    def _shape_misfit(self, spread, pole_f_Hz, gauss_fwhm_Hz, f_model):
        """The shape misfit's sds (Hz) of each peak's centre and FWHM, each shape
        (n_sets, n_peaks) (module docstring, "A stiffness spread";
        :func:`monofit.inference.spread_widths.spread_shape_misfit`): those of the branch
        nearest the peak in frequency (0 where there is none)."""
        spread = np.asarray(spread, float)[:, None, None]
        centre, fwhm = spread_shape_misfit(spread, pole_f_Hz, gauss_fwhm_Hz)
        with np.errstate(invalid="ignore"):
            gap = np.abs(self.f[None, :, None] - f_model)
        gap = np.where(np.isnan(gap), np.inf, gap)
        nearest = np.argmin(gap, axis=-1)[..., None]
        have = np.isfinite(np.take_along_axis(gap, nearest, axis=-1)[..., 0])
        pick = [np.where(have, np.nan_to_num(np.take_along_axis(v, nearest, axis=-1)[..., 0]),
                         0.0) for v in (centre, fwhm)]
        return pick[0], pick[1]

    # ------------------------------------------------------------------ the likelihood

    @classmethod
    def of_scene(cls, problem: FitProblem, peaks, scene, *, verify: bool = True
                 ) -> PeakLikelihood:
        """The likelihood of `peaks` as a fit of `scene` builds it: the scene's visibility
        rule and the walk-off width of its ``[measurement]``'s spots
        (:func:`monofit.inference.walkoff.record_walkoff_width_m`; None without one)."""
        return cls(problem, peaks, verify=verify, visibility=scene.visibility,
                   walkoff_width_m=record_walkoff_width_m(scene.measurement))

    def _log_law(self, z: np.ndarray) -> np.ndarray:
        """ln of each peak's standard error density at `z` (n_sets, n_peaks, n_max): the
        normal's, or a record model's Student-t with nu_i degrees of freedom (unit scale:
        the sigmas are the t's scales)."""
        normal = -0.5 * z * z - _LN_SQRT_2PI
        if self.t_dof is None:
            return normal
        nu = self.t_dof[None, :, None]
        finite = np.isfinite(nu)
        nu = np.where(finite, nu, 3.0)
        student = (gammaln(0.5 * (nu + 1.0)) - gammaln(0.5 * nu) - 0.5 * np.log(nu * math.pi)
                   - 0.5 * (nu + 1.0) * np.log1p(z * z / nu))
        return np.where(finite, student, normal)

    def _log_pair(self, z: np.ndarray, zw: np.ndarray) -> np.ndarray:
        """ln of each peak's standard joint density of its centre's and its FWHM's errors
        `z`, `zw`: independent (:meth:`_log_law` of each), or with a record model's
        correlations r_i the bivariate normal, or the bivariate Student-t with nu_i degrees
        of freedom, whose marginals are those of :meth:`_log_law`."""
        record = self.record_model
        if record is None or record.correlation is None:
            return self._log_law(z) + self._log_law(zw)
        r = record.correlation[None, :, None]
        one_minus = 1.0 - r * r
        q = (z * z - 2.0 * r * z * zw + zw * zw) / one_minus
        normal = -0.5 * q - 2.0 * _LN_SQRT_2PI - 0.5 * np.log(one_minus)
        if self.t_dof is None:
            return normal
        nu = self.t_dof[None, :, None]
        finite = np.isfinite(nu)
        nu = np.where(finite, nu, 3.0)
        student = (gammaln(0.5 * (nu + 2.0)) - gammaln(0.5 * nu) - np.log(nu * math.pi)
                   - 0.5 * np.log(one_minus) - 0.5 * (nu + 2.0) * np.log1p(q / nu))
        return np.where(finite, student, normal)

    def data_lines(self, values, n_sets: int):
        """The peaks' centres and FWHMs (Hz), each shape (n_sets, n_peaks) (None for the
        FWHMs without measured widths), as each parameter set compares them with its lines:
        the peaks' own, or with a record model's slopes
        (:class:`monofit.formats.peaks.RecordModel`) moved by sum_j D_ij (theta_j -
        theta_0j), the extraction's response beyond the likelihood's
        (:mod:`monofit.studies.record_correction`)."""
        f = np.broadcast_to(self.f[None, :], (n_sets, self.n_peaks))
        fwhm = None if self.fwhm is None else np.broadcast_to(self.fwhm[None, :], f.shape)
        if self.record_model is not None and self.record_model.has_slopes:
            move_f, move_fwhm = self.record_model.offsets(values, n_sets)
            f = f - move_f
            if fwhm is not None:
                fwhm = fwhm - move_fwhm
        return f, fwhm

    def terms(self, u, width_floor: float = 0.0) -> PeakTerms:
        """Every per-peak term at sampling-space points `u`, shape (n_sets, ndim).

        `width_floor` c > 0 widens every noise width to sqrt(s_i^2 + (c f_i)^2) (and each
        FWHM width to sqrt(t_i^2 + (2 c f_i)^2)), a smoother landscape for the least-squares
        search (:mod:`monofit.inference.least_squares`); c = 0 (the default) is the
        likelihood itself.
        """
        start = time.perf_counter()
        u = np.atleast_2d(np.asarray(u, dtype=float))
        n_sets = u.shape[0]
        omega, detect = self._solve(u)
        ok = np.isfinite(omega).any(axis=(1, 2))
        values = self.problem.values(u)
        velocity = None
        if self.walkoff_width_m is not None:
            velocity = self._group_velocity(u, omega)[:, self.k_index, :]
        pole_halfwidth = None
        if "stiffness_spread" in values:
            pole = omega[:, self.k_index, :] / (2.0 * math.pi)
            pole_halfwidth = pole.imag if np.iscomplexobj(pole) else np.zeros(pole.shape)
            omega = self._broadened(values, omega)
        f_complex = omega[:, self.k_index, :] / (2.0 * math.pi)  # (S, n, n_max)
        f_model = f_complex.real if np.iscomplexobj(f_complex) else f_complex
        halfwidth = (f_complex.imag if np.iscomplexobj(f_complex)
                     else np.where(np.isnan(f_model), np.nan, 0.0))
        if np.iscomplexobj(f_complex):
            f_model = np.where(np.isnan(f_complex.imag), np.nan, f_model)
        gauss = None
        shape = None
        if pole_halfwidth is not None:
            # the record's width of a spread line: the Voigt of the mean pole's Lorentzian
            # and the spread's Gaussian, not the |<H>|^2 width (module docstring)
            gauss = spread_gaussian_fwhm(halfwidth, pole_halfwidth)
            halfwidth = np.where(gauss > 0, np.clip(pole_halfwidth, 0.0, None), halfwidth)
            gauss = np.nan_to_num(gauss, nan=0.0)
            if self.from_records:
                shape = self._shape_misfit(values["stiffness_spread"], pole.real, gauss,
                                           f_model)
        if velocity is not None:
            # the record's width: the sample's Lorentzian and the walk-off Gaussian
            walkoff = np.nan_to_num(walkoff_fwhm(velocity, self.walkoff_width_m), nan=0.0)
            gauss = walkoff if gauss is None else np.hypot(gauss, walkoff)
            halfwidth = 0.5 * voigt_fwhm(2.0 * halfwidth, gauss)
        elif gauss is not None:
            halfwidth = np.where(gauss > 0, 0.5 * voigt_fwhm(2.0 * halfwidth, gauss), halfwidth)

        width2 = np.zeros((n_sets, self.n_peaks))
        if self.sigma is not None:
            width2 = width2 + self.sigma[None, :] ** 2
        if "jitter_Hz" in values:
            width2 = width2 + values["jitter_Hz"][:, None] ** 2
        if width_floor:
            width2 = width2 + (width_floor * self.f[None, :]) ** 2
        width = np.sqrt(width2)
        eps = values.get("outlier_fraction", np.zeros(n_sets))[:, None]
        fwhm_width = None
        if self.fwhm is not None:
            if self.fwhm_sigma is not None:
                fwhm_width2 = np.broadcast_to(self.fwhm_sigma[None, :] ** 2, width.shape)
                if width_floor:
                    fwhm_width2 = fwhm_width2 + (2.0 * width_floor * self.f[None, :]) ** 2
                fwhm_width = np.sqrt(fwhm_width2)
            else:
                fwhm_width = 2.0 * width  # Cramer-Rao: sigma(FWHM) = 2 sigma(f)
        if shape is not None:
            width = np.sqrt(width**2 + shape[0] ** 2)
            if fwhm_width is not None:
                fwhm_width = np.sqrt(fwhm_width**2 + shape[1] ** 2)

        f_data, fwhm_data = self.data_lines(values, n_sets)
        with np.errstate(invalid="ignore", divide="ignore"):
            z = (f_data[:, :, None] - f_model) / width[:, :, None]
            if fwhm_width is None:
                log_normal = self._log_law(z) - np.log(width)[:, :, None]
            else:
                zw = (fwhm_data[:, :, None] - 2.0 * halfwidth) / fwhm_width[:, :, None]
                log_normal = (self._log_pair(z, zw) - np.log(width)[:, :, None]
                              - np.log(fwhm_width)[:, :, None])
            log_normal = np.where(np.isnan(f_model), -np.inf, log_normal)
            # unlabelled: weights w_b / sum_b w_b over the branches at the peak's k
            w = detect[:, self.k_index, :] if detect is not None else \
                np.where(np.isnan(f_model), 0.0, 1.0)
            ln_branch = log_normal + np.log(w) - np.log(w.sum(axis=-1, keepdims=True))
            if self.labelled.any():
                slot = np.arange(f_model.shape[-1])[None, None, :]
                own = slot == self.label[None, :, None]
                ln_branch = np.where(
                    self.labelled[None, :, None], np.where(own, log_normal, -np.inf),
                    ln_branch,
                )
            ln_keep = np.log1p(-eps)
            bulk = None
            if self.bulk_lines:
                lam = values["bulk_line_fraction"][:, None]
                ln_keep = np.log(np.clip(1.0 - eps - lam, 0.0, None))
                bulk = self._bulk_line_terms(values, width, fwhm_width, f_data)
            ln_inlier = ln_keep + _logsumexp(ln_branch, axis=-1)
            if bulk is not None:
                ln_inlier = np.logaddexp(ln_inlier, _logsumexp(bulk[1], axis=-1))
            ln_outlier = np.broadcast_to(np.log(eps) - self.ln_window, ln_inlier.shape)
            if fwhm_width is not None:
                ln_outlier = ln_outlier - np.log(OUTLIER_FWHM_RANGE * self.f)[None, :]
            log_density = np.logaddexp(ln_inlier, ln_outlier)
            outlier_probability = np.exp(ln_outlier - log_density)
            branch_probability = np.exp(
                np.broadcast_to(ln_keep, ln_inlier.shape)[:, :, None] + ln_branch
                - log_density[:, :, None])
            bulk_probability = bulk_width = None
            if bulk is not None:
                bulk_width = bulk[2]
                f_model, halfwidth, branch_probability = self._with_bulk_columns(
                    f_model, halfwidth, branch_probability, bulk[0],
                    np.exp(bulk[1] - log_density[:, :, None]))
                bulk_probability = np.nan_to_num(
                    branch_probability[..., -len(BULK_LINES):], nan=0.0).sum(axis=-1)
        log_density = np.where(ok[:, None], log_density, -np.inf)
        outlier_probability = np.where(np.isnan(outlier_probability), 1.0, outlier_probability)
        branch_probability = np.nan_to_num(branch_probability, nan=0.0)
        log_likelihood = np.where(ok, log_density.sum(axis=1), -np.inf)
        log_likelihood = np.where(np.isnan(log_likelihood), -np.inf, log_likelihood)

        self.n_calls += 1
        self.n_sets += n_sets
        self.time_s += time.perf_counter() - start
        return PeakTerms(
            log_likelihood=log_likelihood,
            log_density=log_density,
            outlier_probability=outlier_probability,
            branch_probability=branch_probability,
            f_model_Hz=f_model,
            width_Hz=width,
            ok=ok,
            halfwidth_model_Hz=halfwidth,
            fwhm_width_Hz=fwhm_width,
            bulk_line_probability=bulk_probability,
            bulk_line_width_Hz=bulk_width,
        )

    # ------------------------------------------------------------------ bulk-wave lines

    def _bulk_line_terms(self, values, width, fwhm_width, f_data):
        """The bulk lines at each peak (module docstring, "Bulk-wave lines"), `f_data` the
        peaks' centres as :meth:`data_lines` gives them: their
        frequencies f_j (1 + delta_j), shape (n_sets, n_peaks, 2) (Hz), and
        ln(lambda / 2 N(f_i; ...)) (times the outlier's width density with measured widths),
        same shape; -inf for a labelled peak; and the widths sqrt(s_i^2 + (r_j f_j)^2) (Hz),
        same shape."""
        substrate = self.problem.monolayer.substrate
        n_sets = width.shape[0]
        speeds = np.stack([
            np.asarray(values.get("substrate_c_T_m_per_s", np.full(n_sets, substrate.c_T)),
                       float),
            np.asarray(values.get("substrate_c_L_m_per_s", np.full(n_sets, substrate.c_L)),
                       float)], axis=-1)                                     # (S, 2)
        k = np.asarray(self.peaks.k_rad_per_m, float)
        f_line = (speeds[:, None, :] * k[None, :, None] / (2.0 * math.pi)
                  * (1.0 + np.asarray(BULK_LINE_OFFSET))[None, None, :])
        scale = np.sqrt(width[:, :, None] ** 2
                        + (np.asarray(BULK_LINE_SCATTER)[None, None, :] * f_line) ** 2)
        z = (f_data[:, :, None] - f_line) / scale
        lam = values["bulk_line_fraction"][:, None, None]
        with np.errstate(divide="ignore"):
            ln = (-0.5 * z * z - np.log(scale) - _LN_SQRT_2PI
                  + np.log(lam / len(BULK_LINES)))
        if fwhm_width is not None:
            ln = ln - np.log(OUTLIER_FWHM_RANGE * self.f)[None, :, None]
        if self.labelled.any():
            ln = np.where(self.labelled[None, :, None], -np.inf, ln)
        return f_line, ln, scale

    def _with_bulk_columns(self, f_model, halfwidth, branch_probability, f_line,
                           line_probability):
        """The branches' columns padded to :attr:`n_branch_columns` (so that the bulk lines
        keep their columns from one parameter set to the next), then the bulk lines'."""
        n = f_model.shape[-1]
        self.n_branch_columns = max(self.n_branch_columns, n)
        pad = ((0, 0), (0, 0), (0, self.n_branch_columns - n))
        f_model = np.pad(f_model, pad, constant_values=np.nan)
        halfwidth = np.pad(halfwidth, pad, constant_values=np.nan)
        branch_probability = np.pad(branch_probability, pad, constant_values=0.0)
        line_half = (np.broadcast_to(0.5 * self.fwhm[None, :, None], f_line.shape)
                     if self.fwhm is not None else np.zeros(f_line.shape))
        return (np.concatenate([f_model, f_line], axis=-1),
                np.concatenate([halfwidth, line_half], axis=-1),
                np.concatenate([branch_probability, line_probability], axis=-1))

    def __call__(self, u, width_floor: float = 0.0) -> np.ndarray:
        """ln L at sampling-space points `u`, shape (n_sets, ndim) -> (n_sets,)."""
        return self.terms(u, width_floor).log_likelihood


class LogPosterior:
    """ln prior + ln L in the sampling space, vectorised: what emcee calls.

    Points outside the bounds get -inf without a forward solve. A NaN (there should be
    none) is counted in :attr:`n_nan` and replaced by -inf.
    """

    def __init__(self, likelihood: PeakLikelihood) -> None:
        self.likelihood = likelihood
        self.problem = likelihood.problem
        self.n_nan = 0

    def __call__(self, u) -> np.ndarray:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        log_prior = self.problem.log_prior(u)
        inside = np.isfinite(log_prior)
        out = np.full(u.shape[0], -np.inf)
        if inside.any():
            out[inside] = log_prior[inside] + self.likelihood(u[inside])
        nan = np.isnan(out)
        if nan.any():
            self.n_nan += int(nan.sum())
            out[nan] = -np.inf
        return out


def _has_bulk_line_term(problem: FitProblem) -> bool:
    """Whether the likelihood has the bulk-line term: ``bulk_line_fraction`` free, or held
    at a positive value."""
    return ("bulk_line_fraction" in problem.names
            or problem.fixed.get("bulk_line_fraction", 0.0) > 0.0)


def _logsumexp(x: np.ndarray, axis: int) -> np.ndarray:
    """log(sum(exp(x))) along `axis`; -inf (not NaN) where every term is -inf."""
    top = np.max(x, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.sum(np.exp(x - top), axis=axis)) + np.squeeze(top, axis=axis)
