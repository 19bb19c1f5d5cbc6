"""The detector's noise model: white noise through a two-pole low pass, sampled.

A transient-grating record's noise is the photodetector's and amplifier's broadband noise
through the detector's response, a two-pole low pass H(f) = 1 / (1 + i f / f_c)^2, then
digitised. The digitiser's own input band ends at the Nyquist frequency (a scope's analog
bandwidth lies below it), so the sampled noise has the power spectrum, in cycles per sample
nu = f dt, of

    S(nu) = s^2 |H(nu)|^2 / int_{-1/2}^{1/2} |H(x)|^2 dx,     |H(nu)|^2 = (1 + (nu / nu_c)^2)^-2,

abs(nu) <= 1/2, nu_c = f_c dt: one shape parameter nu_c beside the variance s^2 = c_0. Its
autocovariance c_l = int S(nu) exp(2 pi i nu l) dnu is taken by an FFT of S on a grid of
:data:`SPECTRUM_GRID` frequencies (the integrand is smooth: the Riemann sum's error is below
1e-6 of c_0, tested). Without the band limit (the continuous process sampled, its spectrum
aliased) it would be c_l = s^2 (1 + a l) exp(-a l), a = 2 pi nu_c, an ARMA(2, 1); the two
differ by 1 % of c_0 at 1 GHz sampled every 0.18 ns and the band-limited one is what the lab
simulator draws (:mod:`monofit.studies.lab_traces`, its noise is filtered on the FFT's
frequencies up to the Nyquist frequency). Measured on 145-sample runs of that noise: nu_c by
the likelihood below within 1.3 % on average (sd 10 %), the spectrum at 131 MHz 0.99 of the
truth (sd 0.125 of its square root), where the AR(2) of the same samples is 0.905 of it
(sd 0.15): the two-pole low pass is no AR(2), and with one shape parameter fewer its level
at the low end scatters less.

Why the line's sigmas need it: the sigma of a frequency is set by the noise spectrum across
the line's band and, through the background's columns, down to zero frequency. An AR(2)
fitted to 145 samples puts that low end 5-9 % below a two-pole detector's on average and
scatters by 0.2-0.3 of it from draw to draw (docs/extraction.md, "The noise model's own
uncertainty"): an error over such a sigma has tails heavier than a Gaussian's, and the
95 % intervals fall short while the 68 % ones hold.

The model is fitted by the restricted (residual) likelihood of the least-squares fit
(Harville 1977, JASA 72, 320), exact for a Gaussian stationary noise of covariance
Sigma = s^2 R(nu_c): with the columns J (shape (N, P)) and residual r of the fit,

    -l_R = (N - P) / 2 ln RSS_R + 1/2 ln det R + 1/2 ln det(J^T R^-1 J),
    RSS_R = r^T (R^-1 - R^-1 J (J^T R^-1 J)^-1 J^T R^-1) r,      s^2 = RSS_R / (N - P),

computed through the Cholesky factor R = L L^T (L^-1 J = Q U, ln det R = 2 sum ln L_ii).
Independent runs of the same noise (the pre-trigger record before the pump, a constant its
only column, and the fitted samples: their gap is far longer than the noise's correlation)
add their terms, with one s^2 profiled over their N - P summed. The same function gives the
exact restricted likelihood of an AR(p) noise model (:func:`ar_autocovariance`), so that the
two are compared on the same samples (:func:`choose_noise_model`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cholesky, solve_triangular, toeplitz
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter, lfiltic
from scipy.stats import chi2

from ._uncertainty import covariance_under

__all__ = ["AR_EVIDENCE", "CONSISTENCY_LEVEL", "CUTOFF_BOUNDS", "DETECTOR_MAX_SAMPLES",
           "SPECTRUM_GRID", "NoiseChoice", "ar_autocovariance", "choose_noise_model",
           "consistency_statistic", "detector_autocovariance", "detector_spectrum",
           "fit_detector", "inflation", "restricted_likelihood"]

#: Frequencies of the grid the band-limited autocovariance is integrated on (at least 8
#: times the lags wanted).
SPECTRUM_GRID = 8192
#: Longest run of samples the detector model is fitted to (the exact likelihood's Cholesky
#: factor costs N^3 / 3 per evaluation, about 40 evaluations): a longer fitted record keeps
#: the autoregressive model, a longer pre-trigger record is used by its last samples.
DETECTOR_MAX_SAMPLES = 1024
#: Bounds of nu_c = f_c dt searched: 1e-3 (a record 160 samples in a correlation time)
#: to 4 (flat within 6 % up to the Nyquist frequency: white).
CUTOFF_BOUNDS = (1e-3, 4.0)
#: Level of the test that the residual and the pre-trigger record hold one noise
#: (:func:`choose_noise_model`).
CONSISTENCY_LEVEL = 1e-3
#: BIC difference by which an autoregressive noise model must beat the detector's to
#: replace it (:func:`choose_noise_model`).
AR_EVIDENCE = 10.0


def detector_spectrum(nu: np.ndarray, cutoff: float) -> np.ndarray:
    """|H|^2 = (1 + (nu / nu_c)^2)^-2 of the two-pole low pass at `nu` (cycles per sample),
    `cutoff` = nu_c (unnormalised)."""
    return 1.0 / (1.0 + (np.asarray(nu, dtype=float) / cutoff) ** 2) ** 2


def detector_autocovariance(cutoff: float, count: int) -> np.ndarray:
    """c_0 ... c_(count-1) of the band-limited two-pole noise of unit variance (module
    docstring), shape (count,)."""
    grid = max(SPECTRUM_GRID, 8 * count)
    power = detector_spectrum(np.fft.fftfreq(grid), cutoff)
    acov = np.fft.ifft(power).real
    return acov[:count] / acov[0]


def ar_autocovariance(phi, count: int) -> np.ndarray:
    """c_0 ... c_(count-1) of the stationary AR(p) x_t = sum_i phi_i x_(t-i) + e_t of unit
    innovation variance: the Yule-Walker equations solved for c_0 ... c_p, then
    c_l = sum_i phi_i c_(l-i)."""
    phi = np.asarray(phi, dtype=float)
    p = len(phi)
    # Unknowns c_0 ... c_p: c_k - sum_i phi_i c_|k-i| = delta_k0 (unit innovation).
    system = np.eye(p + 1)
    for k in range(p + 1):
        for i in range(1, p + 1):
            system[k, abs(k - i)] -= phi[i - 1]
    rhs = np.zeros(p + 1)
    rhs[0] = 1.0
    head = np.linalg.solve(system, rhs)
    if count <= p + 1 or p == 0:
        return np.concatenate((head, np.zeros(max(count - p - 1, 0))))[:count]
    # The recursion as an IIR filter of zero input started from c_p ... c_1.
    denominator = np.concatenate(([1.0], -phi))
    state = lfiltic([1.0], denominator, head[p:0:-1])
    tail, _ = lfilter([1.0], denominator, np.zeros(count - p - 1), zi=state)
    return np.concatenate((head, tail))


def restricted_likelihood(acov: np.ndarray, blocks) -> tuple[float, float, int]:
    """(-l_R, s^2, N - P) of the noise of autocovariance shape `acov` (c_0 first, at least
    as long as the longest block) over `blocks`, each (columns, residual) of shapes (N, P)
    and (N,) (module docstring); inf where R is not positive definite or the residual
    lies in the columns. -l_R is whole, (N - P) / 2 (ln(2 pi s^2) + 1) + ln det R / 2 +
    ln det(J^T R^-1 J) / 2 with s^2 profiled, so that the values of different partitions
    of the samples into blocks compare (:func:`consistency_statistic`)."""
    rss, dof, logdet = 0.0, 0, 0.0
    for columns, residual in blocks:
        n = len(residual)
        try:
            lower = cholesky(toeplitz(acov[:n]), lower=True)
        except np.linalg.LinAlgError:
            return math.inf, math.nan, 0
        white_columns = solve_triangular(lower, columns, lower=True)
        white_residual = solve_triangular(lower, residual, lower=True)
        q, u = np.linalg.qr(white_columns)
        left = white_residual - q @ (q.T @ white_residual)
        diagonal = np.abs(np.diag(u))
        if not np.all(diagonal > 0):
            return math.inf, math.nan, 0
        rss += float(left @ left)
        dof += n - columns.shape[1]
        logdet += 2.0 * float(np.sum(np.log(np.diag(lower)))) + 2.0 * float(
            np.sum(np.log(diagonal)))
    if not (rss > 0 and dof > 0):
        return math.inf, math.nan, 0
    variance = rss / dof
    return 0.5 * dof * (math.log(2.0 * math.pi * variance) + 1.0) + 0.5 * logdet, variance, dof


def fit_detector(blocks, tolerance: float = 1e-3) -> tuple[float, float, float]:
    """(nu_c, s^2, -l_R) of the band-limited two-pole noise maximising the restricted
    likelihood over `blocks` (bounded search in ln nu_c, :data:`CUTOFF_BOUNDS`, to
    `tolerance` in ln nu_c)."""
    count = max(len(residual) for _, residual in blocks)

    def objective(log_cutoff):
        return restricted_likelihood(detector_autocovariance(math.exp(log_cutoff), count),
                                     blocks)[0]

    bounds = tuple(math.log(b) for b in CUTOFF_BOUNDS)
    result = minimize_scalar(objective, bounds=bounds, method="bounded",
                             options={"xatol": tolerance})
    cutoff = math.exp(float(result.x))
    value, variance, _ = restricted_likelihood(detector_autocovariance(cutoff, count), blocks)
    return cutoff, variance, value


def _ar_value(blocks, phi) -> float:
    """-l_R of the AR(p) noise `phi` (exact, over `blocks`); inf outside the stationary
    region."""
    phi = np.asarray(phi, dtype=float)
    if not np.all(np.abs(np.roots(np.concatenate(([1.0], -phi)))) < 1.0):
        return math.inf
    count = max(len(residual) for _, residual in blocks)
    return restricted_likelihood(ar_autocovariance(phi, count), blocks)[0]


@dataclass(frozen=True)
class NoiseChoice:
    """The detector model chosen for a fit's sigmas, and what it was chosen against.

    Attributes
    ----------
    cutoff : float
        nu_c = f_c dt of the two-pole low pass (cycles per sample).
    variance : float
        s^2 = c_0 (units of the fitted samples squared).
    count : int
        Samples of the fitted block (the autocovariance's length).
    pretrigger_samples : int
        Samples of the pre-trigger block used (0: none).
    dof : int
        N - P summed over the blocks.
    bic_detector, bic_ar : float
        -2 l_R + q ln N of either model (q its shape parameters: 1 and p).
    """

    cutoff: float
    variance: float
    count: int
    pretrigger_samples: int
    dof: int
    bic_detector: float
    bic_ar: float

    def autocovariance(self, cutoff: float | None = None) -> np.ndarray:
        """c_0 ... c_(count-1) (units squared) at the fitted nu_c, or at `cutoff` with the
        same variance."""
        return self.variance * detector_autocovariance(
            self.cutoff if cutoff is None else cutoff, self.count)


def consistency_statistic(blocks, joint_value: float) -> float:
    """2 (l_R of the fitted block and the pre-trigger block each with its own detector
    model - l_R of one model for both, `joint_value` its -l_R): the likelihood-ratio
    statistic of one noise for both against two (2 parameters more), chi-square of 2
    degrees of freedom where the residual is the noise the pre-trigger record holds."""
    # To 1 % in nu_c (its sd from a few hundred samples is about 10 %): near the optimum
    # -l_R is off by H d^2 / 2, below 0.01 for the curvature H ~ N / 2 of such a record.
    separate = sum(fit_detector([block], tolerance=1e-2)[2] for block in blocks[:2])
    return 2.0 * (joint_value - separate)


def choose_noise_model(blocks, phi) -> NoiseChoice | None:
    """The detector model unless the AR(p) model `phi` beats it by more than
    :data:`AR_EVIDENCE` in BIC over the same `blocks` (exact restricted likelihoods, the
    shape parameters counted: 1 and p), else None (the AR model stays). The first block is
    the fitted samples. The detector's model is maximised; the AR model is taken at `phi`,
    the maximum of its restricted likelihood conditional on its first p samples (the
    extraction's :func:`monofit.extraction._lines._restricted_noise_model`; the exact
    likelihood differs from it by the first p samples' stationary marginal, a term of order
    one against the threshold of 10). Where a pre-trigger block follows, the detector's
    model is used only if the residual is consistent with the noise of the pre-trigger
    record (:func:`consistency_statistic` below the chi-square quantile of 2 degrees of
    freedom at 1 - :data:`CONSISTENCY_LEVEL`): a residual that holds more than that noise
    (a misfit of the lines or the background, smooth in time) is no stationary noise of the
    detector, and one model fitted to both would take the misfit for noise of a lower
    corner (on a realistic spread scene: f_c 244 MHz for the 1 GHz detector, the sigmas 4.3
    times the AR model's); the residual-based sigmas then stay.

    The detector's model is the physical one (the noise of a lab record has come through
    the detector's low pass), the AR(p) a generic stand-in: it replaces the detector's only
    where the data say so very strongly (Kass & Raftery 1995, JASA 90, 773: a BIC
    difference above 10). Measured on the lab benchmark's control (145 samples, the 1 GHz
    detector): by the lower BIC alone the AR model won in 2 of 40 draws, by 1.2 and 2.9,
    and its sigmas there were 2.5 and 0.5 times the true sd (an AR(1) of phi = 0.82 and an
    AR(2): the residual holds little of the noise at the low end, where the two models
    extrapolate apart)."""
    count = len(blocks[0][1])
    if count > DETECTOR_MAX_SAMPLES or len(blocks[0][1]) <= blocks[0][0].shape[1] + 2:
        return None
    samples = sum(len(residual) for _, residual in blocks)
    cutoff, variance, value = fit_detector(blocks)
    if not (math.isfinite(value) and variance > 0):
        return None
    if len(blocks) > 1 and consistency_statistic(blocks, value) > chi2.ppf(
            1.0 - CONSISTENCY_LEVEL, 2):
        return None
    ar_value = _ar_value(blocks, phi)
    penalty = math.log(samples)
    bic_detector = 2.0 * value + 1.0 * penalty
    bic_ar = 2.0 * ar_value + len(phi) * penalty
    if bic_ar < bic_detector - AR_EVIDENCE:
        return None
    _, _, dof = restricted_likelihood(detector_autocovariance(cutoff, count), blocks)
    pretrigger = sum(len(residual) for _, residual in blocks[1:])
    return NoiseChoice(cutoff=cutoff, variance=variance, count=count,
                       pretrigger_samples=pretrigger, dof=dof, bic_detector=bic_detector,
                       bic_ar=bic_ar)


def _sd_and_value(blocks, choice: NoiseChoice, cutoff: float, jac, whiten):
    """(-l_R, ln sd of every parameter) at `cutoff`, s^2 profiled (the variance of
    :func:`restricted_likelihood` at that cutoff)."""
    shape = detector_autocovariance(cutoff, choice.count)
    value, variance, _ = restricted_likelihood(shape, blocks)
    covariance = covariance_under(jac, whiten, variance * shape)
    return value, 0.5 * np.log(np.maximum(np.diag(covariance), 1e-300))


def inflation(blocks, choice: NoiseChoice, jac, whiten, min_dof: float) -> np.ndarray:
    """Factor (>= 1, shape (P,)) on each parameter's sd for the detector model's own
    uncertainty: by the delta method in eta = ln nu_c,

        var ln sd_i = (d ln sd_i / d eta)^2 / H + 1 / (2 (N - P)),

    H the second derivative of -l_R in eta (central differences), the last term the
    variance's chi-square spread; the sd of a Student t of nu_i = 1 / (2 var ln sd_i)
    degrees of freedom over the Gaussian's, sqrt(nu_i / (nu_i - 2)), nu_i at least
    `min_dof` (also where H is not positive)."""
    size = jac.shape[1]
    ceiling = math.sqrt(min_dof / (min_dof - 2.0))
    if size == 0:
        return np.ones(0)
    eta = math.log(choice.cutoff)
    step = 1e-2
    values, logs = [], []
    for shift in (-step, 0.0, step):
        value, log_sd = _sd_and_value(blocks, choice, math.exp(eta + shift), jac, whiten)
        values.append(value)
        logs.append(log_sd)
    curvature = (values[0] - 2.0 * values[1] + values[2]) / step**2
    if not (math.isfinite(curvature) and curvature > 0):
        return np.full(size, ceiling)
    gradient = (logs[2] - logs[0]) / (2.0 * step)
    variance = gradient**2 / curvature + 1.0 / (2.0 * choice.dof)
    nu = np.maximum(1.0 / (2.0 * variance), min_dof)
    return np.sqrt(nu / (nu - 2.0))

