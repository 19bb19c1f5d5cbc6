"""Lines of one trace: detection, matrix-pencil estimate, least-squares refinement, count
chosen by an information criterion, uncertainties from the residual's autocorrelation
(:mod:`._uncertainty`) or the Fisher information."""
from __future__ import annotations

import contextlib
import logging
import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.linalg import lapack
from scipy.optimize import least_squares, minimize
from scipy.stats import chi2
from threadpoolctl import threadpool_limits

from ..formats.peaks import MAX_WIDTH_OVER_FREQUENCY
from . import _detector_noise, _model
from ._pencil import detect_peaks, detection_threshold, pencil_basis, pencil_poles, spectrum
from ._uncertainty import METHODS as UNCERTAINTIES
from ._uncertainty import covariance_under, parameter_covariance

__all__ = ["CRITERIA", "UNCERTAINTIES", "DetectionSpectrum", "ExtractionWarning",
           "LineEstimate", "LineFit", "detection_spectrum", "extract_lines"]

logger = logging.getLogger(__name__)

#: Criteria for the number of lines: score of a model with P parameters and residual sum of
#: squares RSS over N samples (lower is better).
CRITERIA = {
    "bic": lambda rss, n, p: n * math.log(max(rss, 1e-300) / n) + p * math.log(n),
    "aic": lambda rss, n, p: n * math.log(max(rss, 1e-300) / n) + 2.0 * p,
}
_SPACING_RTOL = 1e-6
_MIN_SAMPLES = 16
#: Most samples of one trace. Memory grows as about 500 bytes a sample (the least squares'
#: Jacobian, N x P doubles with P up to 27, and its copies; the detection spectrum
#: zero-padded to 8 N; the pencil's Gram matrix is O(N + L^2)): 10^6 samples peak at
#: 0.61 GB, this bound at 1.0 GB (tests/helpers/bench_extraction_memory.py).
MAX_SAMPLES = 2_000_000
#: Highest order of the autoregressive noise model, and the level of the test that the
#: residual is white (:func:`_noise_model`).
MAX_NOISE_ORDER = 2
WHITENESS_LEVEL = 1e-6
#: Fewest degrees of freedom taken for the noise model's spectrum at a parameter
#: (:func:`_noise_model_inflation`): a sigma at most sqrt(3) times the one the noise model
#: states.
NOISE_MODEL_MIN_DOF = 3.0
#: The covariance methods whose sigmas the detector's noise model states where it is chosen
#: (:func:`_detector_choice`): the model's covariance is then the residual's
#: autocorrelation, estimated with one shape parameter.
DETECTOR_METHODS = ("hac", "white")
#: Relative size below which a triangular factor's diagonal counts as singular.
_RCOND = 1e-12
#: A line whose width lies more than this many sigmas below zero is said to grow (warning).
GROWING_SIGMAS = 3.0
#: Fraction of the samples at the trace's extreme value that says it is clipped (warning).
CLIPPED_FRACTION = 0.01
#: A line parameter within this many samples' worth (1e-3 of an FFT bin for a frequency,
#: of 1 / N for a decay rate) of its bound is taken as pinned there.
_PINNED = 1e-3


class ExtractionWarning(UserWarning):
    """A trace the extraction answered for, with a doubt: a growing line, a clipped signal,
    a better-scoring model left out for a line at a bound."""
_MAX_DECAY_PER_SAMPLE = 1.0
#: BLAS threads of one extraction (:func:`_one_blas_thread`); None leaves the library's own
#: setting (for the benchmark's before/after).
BLAS_THREADS: int | None = 1
#: The backgrounds ``background="auto"`` chooses between, by the criterion.
BACKGROUND_CHOICES = ("exponential", "thermal")
#: Line envelope settings of :func:`extract_lines`.
ENVELOPES = ("exponential", "auto")


@dataclass(frozen=True)
class LineEstimate:
    """One damped sinusoid ``amplitude exp(-gamma (t - t0)) cos(2 pi f (t - t0) + phase)``.

    Conventions: t0 is the time of the trace's first sample; gamma (1/s) is the amplitude
    decay rate, so the power spectrum of the line is a Lorentzian of full width at half
    maximum ``fwhm_Hz = gamma / pi`` (Hz). Every ``*_sigma*`` is a 1-sigma uncertainty at
    the least-squares optimum (of the whitened samples when an autoregressive noise model
    was fitted, :attr:`LineFit.noise_ar`) by the method of :attr:`LineFit.uncertainty`:
    by default the sandwich of the residual's autocorrelation, which holds where the
    residual is not white (band-limited noise, a misfit envelope or background); ``"white"``
    is the Fisher information of white noise. Under an autoregressive noise model each is
    multiplied by the factor of that model's own uncertainty (:func:`_noise_model_inflation`).

    Attributes
    ----------
    f_Hz, sigma_Hz : float
        Frequency (Hz) and its uncertainty (Hz).
    fwhm_Hz, fwhm_sigma_Hz : float
        Full width at half maximum of the line (Hz) and its uncertainty (Hz). Not
        constrained to be positive: for a line narrower than its uncertainty the estimate
        may fall slightly below zero (unbiased; the interval covers zero).
    amplitude, amplitude_sigma : float
        Amplitude at t0 (units of the signal), > 0, and its uncertainty.
    phase_rad, phase_sigma_rad : float
        Phase at t0 (rad, in (-pi, pi]) and its uncertainty (rad).
    envelope : str
        ``"exponential"``, or ``"gaussian"`` for a line
        ``amplitude exp(-gamma (t - t0) - ((t - t_p)^2 - (t0 - t_p)^2) / gaussian_time_s^2)
        cos(...)``, t_p the pump (:attr:`LineFit.pump_time_s`): a wave packet walking out of
        the probe spot from the pump on, exp(-((t - t_p) / tau_g)^2), with its amplitude
        stated at t0. Its spectrum is a Voigt profile and
        ``fwhm_Hz`` the full width at half maximum of that profile, the Fourier transform of
        the symmetric envelope exp(-gamma |t| - (t / tau_g)^2) (Lorentzian gamma / pi and
        Gaussian 2 sqrt(ln 2) / (pi tau_g) combined, within 0.02 %).
    gaussian_time_s : float
        tau_g (s) of a Gaussian line, inf for an exponential one.
    """

    f_Hz: float
    sigma_Hz: float
    fwhm_Hz: float
    fwhm_sigma_Hz: float
    amplitude: float
    amplitude_sigma: float
    phase_rad: float
    phase_sigma_rad: float
    envelope: str = "exponential"
    gaussian_time_s: float = math.inf
    exponential_rate_per_s: float | None = None

    @property
    def decay_rate_per_s(self) -> float:
        """Amplitude decay rate gamma (1/s) of the exponential factor: pi * fwhm_Hz for an
        exponential line."""
        if self.exponential_rate_per_s is not None:
            return self.exponential_rate_per_s
        return math.pi * self.fwhm_Hz

    @property
    def significance(self) -> float:
        """amplitude / amplitude_sigma."""
        return self.amplitude / self.amplitude_sigma if self.amplitude_sigma > 0 else math.inf


@dataclass(frozen=True, eq=False)
class LineFit:
    """The lines extracted from one trace, and how they were chosen.

    Attributes
    ----------
    lines : tuple of LineEstimate
        The lines kept, by ascending frequency.
    background : str
        Background model (``"none"``, ``"constant"``, ``"exponential"``, ``"thermal"``).
    background_parameters : dict of str to float
        ``offset`` (signal units), and for ``"exponential"`` also ``amplitude`` (signal
        units, at t0) and ``rate_per_s`` (1/s): background = offset + amplitude
        exp(-rate (t - t0)); and ``value_at_t0`` (offset + amplitude) and
        ``change_over_record`` (the initial slope times the record, -amplitude rate N dt),
        finite even where a background that hardly decays over the record makes offset
        and amplitude large and of opposite sign (infinite for a rate of exactly 0).
    noise_sigma : float
        Standard deviation of the residual (signal units), sqrt(RSS / (N - P)).
    n_detected : int
        Peaks of the windowed, zero-padded spectrum above the detection threshold.
    n_candidates : int
        Most lines tried (each detected peak may hide two lines).
    n_rejected : int
        Candidate lines left out by the criterion: ``n_candidates - len(lines)``.
    criterion : str
        ``"bic"`` or ``"aic"``.
    scores : tuple of (int, float)
        (number of lines, criterion score) of every model tried.
    covariance : ndarray, shape (4K, 4K)
        Covariance of ``[f_Hz, fwhm_Hz, amplitude, phase_rad]`` of each line in turn.
    success : bool
        Whether the least squares of the chosen model converged.
    message : str
    time_origin_s, sampling_interval_s : float
        t0 and dt (s).
    noise_ar : tuple of float
        Coefficients (phi_1 ... phi_p) of the autoregressive noise model the lines were
        fitted under (generalised least squares on the whitened samples; ``noise_sigma`` is
        then the innovation's standard deviation), empty for white noise.
    uncertainty : str
        How the sigmas and ``covariance`` are stated, one of :data:`UNCERTAINTIES`
        (:mod:`monofit.extraction._uncertainty`); :meth:`with_uncertainty` states them by
        another.
    noise_cutoff_Hz : float or None
        Where the detector's noise model states the sigmas (:func:`_detector_choice`): its
        fitted corner frequency f_c (Hz) of the two-pole low pass; None otherwise (white
        noise, or the autoregressive model ``noise_ar``).
    noise_pretrigger_samples : int
        Samples before the pump (the pre-trigger record) that model was fitted to beside
        the residual (0: none).
    """

    lines: tuple[LineEstimate, ...]
    background: str
    background_parameters: dict
    noise_sigma: float
    n_detected: int
    n_candidates: int
    n_rejected: int
    criterion: str
    scores: tuple
    covariance: np.ndarray
    success: bool
    message: str
    time_origin_s: float
    sampling_interval_s: float
    _theta: np.ndarray = field(repr=False)
    _scale: float = field(repr=False)
    _offset: float = field(repr=False)
    noise_ar: tuple = ()
    _gauss: tuple = field(default=(), repr=False)
    _pump: float = field(default=1.0, repr=False)
    uncertainty: str = "white"
    _restate: object = field(default=None, repr=False)
    noise_cutoff_Hz: float | None = None
    noise_pretrigger_samples: int = 0

    @property
    def pump_time_s(self) -> float:
        """The pump's time t_p (s, the trace's clock): the centre of the Gaussian (walk-off)
        envelopes and the origin of the ``"thermal"`` background's diffusion. The largest
        excursion from the median among the samples before the fit's start, one sample
        before t0 when none is left out."""
        return self.time_origin_s - self._pump * self.sampling_interval_s

    def with_uncertainty(self, method: str) -> LineFit:
        """The same lines with their sigmas and covariance stated by `method` (one of
        :data:`UNCERTAINTIES`, :mod:`monofit.extraction._uncertainty`): no refit, the
        Jacobian and residual at the optimum are kept.

        Raises
        ------
        ValueError
            `method` is not one of them.
        """
        if method not in UNCERTAINTIES:
            raise ValueError(f"`uncertainty` must be one of {list(UNCERTAINTIES)}, got "
                             f"{method!r}")
        return self._restate(method)

    @property
    def f_Hz(self) -> np.ndarray:
        """Frequencies of the lines (Hz), shape (K,)."""
        return np.array([line.f_Hz for line in self.lines])

    @property
    def sigma_Hz(self) -> np.ndarray:
        """Their 1-sigma uncertainties (Hz), shape (K,)."""
        return np.array([line.sigma_Hz for line in self.lines])

    @property
    def fwhm_Hz(self) -> np.ndarray:
        """Full widths at half maximum (Hz), shape (K,)."""
        return np.array([line.fwhm_Hz for line in self.lines])

    def evaluate(self, time_s, background: bool = True) -> np.ndarray:
        """The fitted signal at `time_s` (s), with or without the background."""
        n = (np.asarray(time_s, dtype=float) - self.time_origin_s) / self.sampling_interval_s
        kind = _model.FIT_FORM[self.background] if background else "none"
        theta = self._theta
        if not background:
            k = len(self.lines)
            theta = np.concatenate((theta[: 4 * k], theta[len(theta) - len(self._gauss):]))
        value = _model.model(n, theta, len(self.lines), kind, gauss=self._gauss,
                             pump=self._pump) * self._scale
        return value + self._offset if background else value


def _validate(time_s, signal):
    time = np.asarray(time_s, dtype=float)
    values = np.asarray(signal, dtype=float)
    if time.ndim != 1 or values.shape != time.shape:
        raise ValueError(f"`time_s` and `signal` must be one-dimensional of one length, got "
                         f"shapes {time.shape} and {values.shape}")
    if len(time) < _MIN_SAMPLES:
        raise ValueError(f"`time_s` must have at least {_MIN_SAMPLES} samples, got {len(time)}")
    if len(time) > MAX_SAMPLES:
        raise ValueError(f"the trace has {len(time)} samples, more than the {MAX_SAMPLES} the "
                         f"extraction handles (about 1.3 GB of memory): leave out the samples "
                         f"after the lines have decayed, or average neighbouring samples")
    for name, array in (("time_s", time), ("signal", values)):
        if not np.all(np.isfinite(array)):
            raise ValueError(f"`{name}` must be finite")
    steps = np.diff(time)
    interval = (time[-1] - time[0]) / (len(time) - 1)
    if not (interval > 0 and np.all(np.abs(steps - interval) <= _SPACING_RTOL * interval)):
        raise ValueError("`time_s` must be ascending and evenly spaced")
    return time, values, float(interval)


def extract_lines(
    time_s,
    signal,
    *,
    max_lines: int = 6,
    background: str = "exponential",
    criterion: str = "bic",
    start_s: float | None = None,
    f_min_Hz: float | None = None,
    f_max_Hz: float | None = None,
    pad_factor: int = 8,
    false_alarm: float = 0.01,
    min_significance: float = 4.0,
    envelope: str = "exponential",
    uncertainty: str = "hac",
) -> LineFit:
    """Extract the damped sinusoids (lines) of one transient-grating trace.

    Steps: (1) an initial background (``background`` model, grid over its rate, linear least
    squares) is removed; (2) lines are detected as peaks of the Hann-windowed, zero-padded
    power spectrum above a false-alarm threshold; (3) for K = 0, 1, ... up to twice the
    detected peaks (a peak may hide two unresolved lines; at most `max_lines`), a matrix
    pencil of the background-free signal gives K lines, which are refined together with the
    background by nonlinear least squares in the time domain (scipy ``least_squares``,
    analytic Jacobian; a second start adds the strongest residual peak to the K - 1 optimum);
    (4) K is the one of lowest `criterion` score (BIC: N ln(RSS/N) + P ln N, P the number of
    parameters; the search stops at the first K that does not lower the score) among the
    models whose every line the data need at `min_significance` given the others (its
    amplitude that many times its uncertainty; under a noise model, step 5, also the model
    without it, the others refitted, worse by what a line alone at that significance costs,
    with its frequency as many sd from its neighbour's: :func:`_drop_significance`,
    :func:`_separation_significance`; BIC alone lets a growing or short-lived line fit a
    noise burst) and that have no line parameter at a bound (a frequency at a band edge, a
    decay rate at -1 / N per sample); (5) when the residual is not white (an AR(p) model,
    p <= 2, beats white noise by BIC and a likelihood-ratio test at level 1e-6), steps 3
    and 4 are repeated on
    the samples whitened by that model (generalised least squares); (6) uncertainties are
    the sandwich covariance of the least squares at the optimum (of the whitened samples)
    with the residual's autocorrelation as its middle (`uncertainty`), or the inverse
    Fisher information with the noise variance RSS / (N - p - P); under a noise model (step 5)
    both times the factor of that model's own uncertainty at each parameter,
    sqrt(nu / (nu - 2)) (:func:`_noise_model_inflation`). Under a noise model the ``"hac"``
    and ``"white"`` sigmas are stated under the detector's noise model instead (white noise
    through a two-pole low pass, band-limited at the Nyquist frequency, fitted by the
    restricted likelihood to the residual and to the pre-trigger samples before the pump's
    rise where the trace has them: :func:`_detector_choice`) unless an AR model beats it
    by more than 10 in BIC, the residual holds more than the pre-trigger's noise, or the
    fitted record is longer than 1024 samples; the lines themselves are the same. The
    trace is divided by its largest magnitude before its mean and spread are taken (no
    overflow at 1e200, no underflow at 1e-300). Warnings (:class:`ExtractionWarning`): a
    growing line, a clipped trace.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Sample times (s), ascending, evenly spaced, N >= 16.
    signal : array_like, shape (N,)
        The trace (any units).
    max_lines : int
        Most lines to fit.
    background : {"exponential", "constant", "none"}
        Background model: offset + amplitude exp(-rate (t - t0)) (the thermal grating), an
        offset, or nothing.
    criterion : {"bic", "aic"}
        Chooses the number of lines.
    start_s : float, optional
        Samples before this time (s, the trace's own clock) are left out; t0 is then the
        first sample kept (at least 16 must remain). Default: every sample. The first
        nanoseconds after a step excitation hold the surface's settling (bulk and leaky
        arrivals, the quasi-static deformation), which is neither a damped sinusoid nor
        the background: fitted from t = 0 it biases the lines near it (a stated sigma
        too small by 16 % on silica-isolated at 3 um, :mod:`monofit.studies.synth_traces`).
    f_min_Hz, f_max_Hz : float, optional
        Band searched for lines (Hz). Defaults: 2 / T (a line with fewer than two cycles in
        the record of length T is indistinguishable from the background) and the Nyquist
        frequency less 2 / T.
    pad_factor : int
        The detection spectrum is zero-padded to at least this many times N samples.
    false_alarm : float
        Probability that noise alone gives a detected spectral peak, in (0, 1).
    min_significance : float
        Least significance of a line kept, >= 0: its amplitude / amplitude uncertainty, or
        (under a noise model) the same level of the test of the model without it
        (:func:`_drop_significance`) with its frequency as many sd from its neighbour's.
    envelope : {"exponential", "auto"}
        Line envelopes: every line exponential (a Lorentzian), or per line exponential or
        Gaussian x exponential (a Voigt line, ``exp(-g t - ((t - t_p) / tau_g)^2)``, t_p
        the pump: the walk-off of a wave packet out of the probe spot), chosen by the
        criterion (:func:`_envelopes`).
        A Gaussian envelope also fits the beat of two lines less than 1 / T apart: the
        exponential lines' own fits compete beside the enveloped ones at every K
        (:func:`_search`).
    background : {"exponential", "thermal", "auto", "constant", "none"}
        (Besides those above.) ``"thermal"``: offset + c1 erfc(sqrt(beta tau)) + c2
        exp(-beta tau) / sqrt(tau), tau the time from the pump (the largest excursion of the
        samples before `start_s`; one sample before t0 when none are left out);
        ``"auto"``: ``"exponential"`` or ``"thermal"``, whichever scores lower.
    uncertainty : {"hac", "white", "whittle", "bootstrap"}
        How the sigmas are stated (:mod:`monofit.extraction._uncertainty`): ``"hac"``
        (default) the least squares' sandwich covariance with the residual's
        autocorrelation (Newey-West, Andrews' bandwidth); ``"white"`` the inverse Fisher
        information of white noise; ``"whittle"`` that of the residual's smoothed
        spectrum; ``"bootstrap"`` a linearised moving-block bootstrap of the residual. The
        lines themselves do not depend on it (nor does the choice of their number, made
        with white-noise significances of the whitened samples).

    Returns
    -------
    LineFit
        The lines (f, width, amplitude, phase with uncertainties), the background, and the
        counts of detected, tried and rejected lines.

    Raises
    ------
    ValueError
        An argument is malformed (the message names it), or the trace has more than
        MAX_SAMPLES samples.
    """
    if envelope not in ENVELOPES:
        raise ValueError(f"`envelope` must be one of {list(ENVELOPES)}, got {envelope!r}")
    if uncertainty not in UNCERTAINTIES:
        raise ValueError(f"`uncertainty` must be one of {list(UNCERTAINTIES)}, got "
                         f"{uncertainty!r}")
    with _one_blas_thread():
        result = _extract_lines(time_s, signal, max_lines, background, criterion, start_s,
                                f_min_Hz, f_max_Hz, pad_factor, false_alarm,
                                min_significance, envelope)
        return result if uncertainty == "white" else result.with_uncertainty(uncertainty)


def _one_blas_thread():
    """A context in which BLAS and LAPACK run on one thread (:data:`BLAS_THREADS`).

    The extraction's matrices are small (N x P, P <= 27; the pencil's L x L with L <= 2K + 2
    of N): a 2002 x 17 SVD takes 2.7 ms on one thread. A multithreaded OpenBLAS spins its
    threads on every call, and on a machine whose cores are busy (parallel fits, dask
    workers, other users) the same SVD took 139 ms and a 2002 x 17 J^T J 2.4 ms against
    0.10 ms, measured on a loaded 2-core machine: the work is too small to share, so
    threads only add their waiting."""
    if BLAS_THREADS is None:
        return contextlib.nullcontext()
    return threadpool_limits(limits=BLAS_THREADS, user_api="blas")


def _extract_lines(time_s, signal, max_lines, background, criterion, start_s, f_min_Hz,
                   f_max_Hz, pad_factor, false_alarm, min_significance, envelope) -> LineFit:
    """:func:`extract_lines` after its first checks (which see)."""
    if criterion not in CRITERIA:
        raise ValueError(f"`criterion` must be one of {sorted(CRITERIA)}, got {criterion!r}")
    if isinstance(max_lines, bool) or not isinstance(max_lines, (int, np.integer)) or max_lines < 0:
        raise ValueError(f"`max_lines` must be a non-negative integer, got {max_lines!r}")
    if not (isinstance(min_significance, (int, float)) and min_significance >= 0):
        raise ValueError(f"`min_significance` must be a number >= 0, got {min_significance!r}")
    kinds = BACKGROUND_CHOICES if background == "auto" else (background,)
    score = CRITERIA[criterion]
    results = []
    for kind in kinds:
        detection = _detect(time_s, signal, kind, start_s, f_min_Hz, f_max_Hz, pad_factor,
                            false_alarm)
        results.append(_extract_with(detection, max_lines, score, criterion, pad_factor,
                                     min_significance, envelope == "auto"))
    # The background chosen by the data: the lowest criterion over the same samples, the
    # noise model's coefficients counted as parameters.
    result, refused, _ = min(results, key=lambda item: item[2])
    for message in refused:
        warnings.warn(message, ExtractionWarning, stacklevel=3)
    for line in result.lines:
        if line.fwhm_Hz + GROWING_SIGMAS * line.fwhm_sigma_Hz < 0:
            warnings.warn(f"the line at {line.f_Hz:.6g} Hz grows (fwhm_Hz = {line.fwhm_Hz:.3g} "
                          f"+- {line.fwhm_sigma_Hz:.2g} Hz): the lines of a passive surface "
                          f"decay; check the trace", ExtractionWarning, stacklevel=3)
    clipped = _clipped(detection.values)
    if clipped:
        warnings.warn(clipped, ExtractionWarning, stacklevel=3)
    return result


def _extract_with(detection, max_lines, score, criterion, pad_factor, min_significance,
                  gaussian):
    """Steps 3-6 of :func:`extract_lines` for one background model: (LineFit, messages of
    refused models, criterion of the chosen model with the noise model counted)."""
    time, dt, setting = detection.time, detection.dt, detection.setting
    rate0, residual, peaks = detection.rate0, detection.residual, detection.peaks
    scale, offset = detection.scale, detection.offset
    n_detected = len(peaks)
    k_max = min(max_lines, max(1, 2 * n_detected)) if max_lines else 0
    basis = pencil_basis(residual, 2 * k_max + 2) if k_max else None

    fits, scores, plain = _search(setting, basis, residual, peaks, rate0, k_max, score,
                                  pad_factor, gaussian=gaussian)
    chosen, refused = _choose(fits, scores, setting, min_significance, score, plain)
    n_candidates = max(k for k, _ in scores)
    # Correlated noise: the white-noise criterion and significance take its slow (or
    # narrow-band) wandering for lines. When the residual of the chosen model is not white
    # (an autoregressive model of it beats white noise by BIC and a test at level
    # WHITENESS_LEVEL), the search is repeated on the samples whitened by that model's
    # filter (generalised least squares), and once more with the noise model of that result.
    noise = ()
    for _ in range(2):
        coefficients = _noise_model(setting.y - setting.model(chosen))
        if coefficients is None or (noise and len(coefficients) == len(noise)
                                    and np.max(np.abs(np.subtract(coefficients, noise))) < 0.01):
            break
        noise = tuple(float(c) for c in coefficients)
        setting = replace(setting, whiten=np.concatenate(([1.0], -np.asarray(noise))))
        fits, scores, plain = _search(setting, basis, residual, peaks, rate0, k_max, score,
                                      pad_factor, previous=fits, gaussian=gaussian)
        chosen, refused = _choose(fits, scores, setting, min_significance, score, plain)
        n_candidates = max(n_candidates, max(k for k, _ in scores))
    if noise:
        # The noise model the sigmas are stated under: Yule-Walker's of the residual is too
        # low at the lines' own frequencies (the fit took the noise there); the restricted
        # likelihood accounts for it (:func:`_restricted_noise_model`). The chosen lines are
        # refitted under it from where they are; the search and the line count stay those
        # of the Yule-Walker noise model.
        restricted = _restricted_noise_model(setting, chosen, noise)
        if np.max(np.abs(restricted - np.asarray(noise))) >= 0.01:
            trial_setting = replace(setting, whiten=np.concatenate(([1.0], -restricted)))
            trial = trial_setting.refine(*_fit_start(trial_setting, chosen))
            if not _failing(trial, trial_setting, min_significance):
                chosen, setting = trial, trial_setting
                noise = tuple(float(c) for c in restricted)
    best = chosen.n_lines
    logger.debug("scores %s: %d lines of %d candidates", scores, best, n_candidates)
    detector = _detector_choice(setting, chosen, detection) if noise else None
    result = _line_fit(chosen, setting, best, dt, time[0], scale, offset, n_detected,
                       n_candidates, criterion, tuple(scores), noise, detector=detector)
    comparison = score(chosen.rss, setting.n_eff, chosen.size + len(noise))
    return result, refused, comparison


def _search(setting, basis, residual, peaks, rate0, k_max, score, pad_factor, previous=None,
            gaussian=False):
    """Fits of K = 0, 1, ... lines (step 3 of :func:`extract_lines`) until one more line
    does not lower the score; `previous` (fits of another noise model) adds its K-line
    optimum as a start. Returns (fits by K, [(K, score)], exponential fits by K).

    With `gaussian` each K's best fit has its envelopes tried (:func:`_envelopes`), and the
    best fit of exponential lines only is kept beside it and grows its own ladder (its
    residual's strongest peak is a start of the next K): a Gaussian envelope fits the beat
    of two lines less than 1 / T apart, and a ladder grown from that Gaussian line alone
    never reached the two lines (0.5 / T apart at SNR 100, 6 of 10 draws merged)."""
    n_samples = setting.n_eff
    fits: dict[int, _Fit] = {0: setting.refine([], [], rate0)}
    plain: dict[int, _Fit] = {0: fits[0]} if gaussian else {}
    scores = [(0, score(fits[0].rss, n_samples, fits[0].size))]
    best_score = scores[0][1]
    for k in range(1, k_max + 1):
        starts = [_pencil_start(setting, basis, residual, k, peaks, rate0)]
        starts.append(_residual_start(setting, fits[k - 1], pad_factor))
        if gaussian and plain[k - 1] is not fits[k - 1]:
            starts.append(_residual_start(setting, plain[k - 1], pad_factor))
        if previous is not None and k in previous:
            starts.append(_fit_start(setting, previous[k]))
        candidates = [setting.refine(*start) for start in starts if start[0] is not None]
        fits[k] = min(candidates, key=lambda fit: fit.rss)
        ladder = score(fits[k].rss, n_samples, fits[k].size)
        if gaussian:
            exponential = [fit for fit in candidates if not fit.gauss]
            if exponential:
                plain[k] = min(exponential, key=lambda fit: fit.rss)
            fits[k] = _envelopes(setting, fits[k], score)
            ladder = score(fits[k].rss, n_samples, fits[k].size)
            if k in plain:
                ladder = min(ladder, score(plain[k].rss, n_samples, plain[k].size))
            else:
                plain[k] = fits[k]
        scores.append((k, score(fits[k].rss, n_samples, fits[k].size)))
        if ladder < best_score:
            best_score = ladder
        else:
            break  # one more line did not pay: stop
    return fits, scores, plain


def _envelopes(setting, fit: _Fit, score) -> _Fit:
    """`fit` with a Gaussian envelope factor on each line where it lowers the score.

    The lines are tried in turn (strongest first; a line already Gaussian is kept so):
    line j becomes ``exp(-g n - s^2 n (n + 2 m))`` (the Gaussian centred on the pump, m
    samples before t0), started from half its decay rate as g and s as below, all
    parameters refined together; the change is kept when the
    criterion (one parameter more) falls. A wave packet walking out of the probe spot
    decays as a Gaussian, which exponential lines fit only as two or more lines; an
    exponential line gains nothing (its s goes to zero, the criterion rises by ln N)."""
    n_samples = setting.n_eff
    best, best_score = fit, score(fit.rss, n_samples, fit.size)
    k = fit.n_lines
    amplitude = [math.hypot(fit.theta[4 * j + 2], fit.theta[4 * j + 3]) for j in range(k)]
    for j in np.argsort(amplitude)[::-1]:
        if j in best.gauss:
            continue
        f, g, rate, gauss, spread = _fit_start(setting, best)
        rate_j = max(g[j], 1.0 / len(setting.n))
        g[j] = 0.5 * rate_j
        # s^2 n (n + 2 m) at the line's 1/e time n = 1 / rate_j is (s / rate_j)^2 (1 + 2 m
        # rate_j): s = rate_j / 2 / sqrt(1 + 2 m rate_j) keeps the start's 1/e time as it is
        # for a Gaussian centred on t0 (m = 0).
        start_spread = 0.5 * rate_j / math.sqrt(1.0 + 2.0 * setting.pump * rate_j)
        gauss, spread = gauss + (int(j),), list(spread) + [start_spread]
        trial = setting.refine(f, g, rate, gauss, spread)
        trial_score = score(trial.rss, n_samples, trial.size)
        if trial_score < best_score:
            best, best_score = trial, trial_score
    return best


def _choose(fits, scores, setting, min_significance, score, plain=None):
    """The fit of lowest score among the models whose every line is significant and has no
    parameter at a bound (step 4), and a message for each better-scoring significant model
    refused for a growing line.

    A model with lines that fail (below `min_significance`, or at a bound) is not thrown
    away whole: those lines are dropped and the rest refitted from where they were, and that
    smaller model competes by its own score. One badly determined line (the misfit of a
    background pinned at the band's edge) thus never vetoes a line at 60 sigma. `plain`
    (exponential-envelope fits by K, :func:`_search`) competes beside `fits` where it
    differs."""
    candidates, refused = [], []
    models = []
    for k, value in scores:
        models.append((k, value, fits[k]))
        if plain and k in plain and plain[k] is not fits[k]:
            models.append((k, score(plain[k].rss, setting.n_eff, plain[k].size), plain[k]))
    for k, value, fit in models:
        bad = _failing(fit, setting, min_significance)
        pinned = setting.pinned(fit.theta, k)
        growing = [text for kind, text in pinned if kind == "growing"]
        if not bad:
            candidates.append((value, fit))
            continue
        if growing and _weakest(fit, setting.n_eff) >= min_significance:
            refused.append((value, f"a model of {k} line{'s' if k > 1 else ''} with a lower "
                                   f"score left out for {'; '.join(growing)}"))
        reduced = fit
        while bad and reduced.n_lines:
            f, g, rate, gauss, spread = _fit_start(setting, reduced)
            keep = [j for j in range(reduced.n_lines) if j not in bad]
            new_gauss = tuple(keep.index(j) for j in gauss if j in keep)
            new_spread = [s for j, s in zip(gauss, spread) if j in keep]
            reduced = setting.refine([f[j] for j in keep], [g[j] for j in keep], rate,
                                     new_gauss, new_spread)
            bad = _failing(reduced, setting, min_significance)
        if not bad:
            candidates.append((score(reduced.rss, setting.n_eff, reduced.size), reduced))
    value, best = min(candidates, key=lambda item: item[0])
    messages = [text for refused_value, text in refused if refused_value < value]
    return best, messages


def _failing(fit: _Fit, setting, min_significance) -> list[int]:
    """Indices of the lines of `fit` the data do not need at `min_significance`
    (:func:`_drop_significance`), with a parameter at a bound (:meth:`_Setting.pinned`) or
    overdamped (fwhm above MAX_WIDTH_OVER_FREQUENCY times f).

    A line passes at once when its marginal amplitude significance a / sigma_a (the
    inverse Fisher information of every parameter) reaches the level: that is the
    linearisation of the drop test, equal to it for a line alone beside the background.
    Otherwise the drop test itself decides: the marginal significance of a line next to a
    close one is small however much the pair is needed, because the neighbour's frequency
    and amplitude columns nearly span its own (two lines 0.5 / T apart in band-limited
    noise: 2.3-2.9 each while the one-line model is worse by a BIC of 95-110)."""
    k = fit.n_lines
    if not k:
        return []
    variance = fit.rss / max(setting.n_eff - fit.size, 1)
    covariance = _model.covariance_from_jacobian(fit.jacobian, variance)
    values, line_covariance = _model.physical_lines(fit.theta, covariance, k, 1.0,
                                                    gauss=fit.gauss)
    sigma = np.sqrt(np.maximum(np.diag(line_covariance)[2::4], 1e-300))
    bad = {j for j in range(k) if setting.pinned(fit.theta[4 * j: 4 * j + 4], 1)}
    # Overdamped (fwhm above 2 f, a quality factor below 1/2): a response that does not
    # oscillate is no line but the background's misfit, and no peaks file holds it.
    bad |= {j for j in range(k) if values[j, 1] > MAX_WIDTH_OVER_FREQUENCY * values[j, 0]}
    weak = [j for j in range(k) if j not in bad and values[j, 2] / sigma[j] < min_significance]
    if setting.whiten is None:
        # White residuals: the marginal rule alone. There the drop test split a line of
        # non-Lorentzian shape in two that the marginal rule refuses (silica-vertical at
        # 28 um: 136.0 MHz into 134.75 and 136.32; steel-beads-mm at 200 mm: a third line),
        # while close pairs were already resolved by it (two lines 0.5 / T apart at SNR 100:
        # 1.00 of the draws). The drop test is for the whitened samples, where the pair's
        # marginal significances fall to 2.3-2.9 (band-limited noise at the pair's
        # frequency) and the pair was resolved in 0.35 of the lab traces.
        bad |= set(weak)
    else:
        bad |= {j for j in weak if _separation_significance(fit.theta, covariance, k, j)
                < min_significance or _drop_significance(fit, setting, j) < min_significance}
    return sorted(bad)


def _separation_significance(theta, covariance, k: int, j: int) -> float:
    """|f_j - f_i| / sd(f_j - f_i) for the line i nearest line `j` in frequency (inf when
    it is alone), from the parameter `covariance` of `theta` (`k` lines).

    A line the marginal test refuses is kept by the drop test only when it is also a line
    of its own: a neighbour whose shape the model misfits (a frequency that drifts, an
    envelope that is not exponential) is fitted better with a second line at nearly its
    frequency, which the data need given that model, but whose frequency is not
    distinguishable from the neighbour's (a line at 200 MHz drifting by 0.1 / T over the
    record, SNR 100: companions 0.6-1.0 MHz away, 0.8-3.8 sd of the difference, in four
    draws). The level is `min_significance` again."""
    frequencies = theta[0: 4 * k: 4]
    others = [i for i in range(k) if i != j]
    if not others:
        return math.inf
    i = min(others, key=lambda other: abs(frequencies[other] - theta[4 * j]))
    variance = covariance[4 * j, 4 * j] + covariance[4 * i, 4 * i] - 2 * covariance[4 * j, 4 * i]
    if not variance > 0:
        return 0.0
    return abs(theta[4 * j] - theta[4 * i]) / math.sqrt(variance)


def _drop_significance(fit: _Fit, setting, j: int) -> float:
    """Significance of line `j` of `fit` given the other lines: the test of the model
    without it, the others and the background refitted, in units of sigmas.

    With s^2 = RSS / (N - P) the noise variance of `fit` (P parameters), the drop statistic
    is D = (RSS_-j - RSS) / s^2, RSS_-j the residual sum of squares of the refit without
    line j. D is no chi-square of a known number of degrees of freedom (under the null of
    no line its frequency and decay are not identified), so its threshold is taken from the
    marginal amplitude test, z = a / sigma_a, whose level (4 sigma, `min_significance`)
    is calibrated on noise: for a line alone beside the background both tests are the same
    one, linearised, and D = kappa z^2 with

        kappa = ||P_B m||^2 var_own(a) / a^2 >= 1,

    m the line's (whitened) signal, P_B the projection off the background's columns and
    var_own(a) the amplitude's variance (unit noise) from the line's own and the
    background's columns only. kappa is the share of the amplitude's information that the
    line's own decay, frequency and phase take (2 for a line that dies within the record, 4
    for one that does not decay: sigma_a doubles when the decay is free). The significance
    returned is sqrt(D / kappa): the marginal significance the line would have if alone, times
    the square root of the share of its signal that the other lines cannot take over when
    it is dropped. It does not fall because a neighbour is correlated with the line, only
    because the neighbour can replace it. A line whose signal the background spans (kappa
    undefined) has significance 0."""
    k = fit.n_lines
    kappa = _self_information_ratio(fit, setting, j)
    if not math.isfinite(kappa):
        return 0.0
    f, g, rate, gauss, spread = _fit_start(setting, fit)
    keep = [i for i in range(k) if i != j]
    reduced = setting.refine([f[i] for i in keep], [g[i] for i in keep], rate,
                             tuple(keep.index(i) for i in gauss if i != j),
                             [s for i, s in zip(gauss, spread) if i != j])
    variance = fit.rss / max(setting.n_eff - fit.size, 1)
    drop = max(reduced.rss - fit.rss, 0.0) / variance
    return math.sqrt(drop / kappa)


def _self_information_ratio(fit: _Fit, setting, j: int) -> float:
    """kappa of :func:`_drop_significance` for line `j` of `fit`, or inf when its signal
    lies in the span of the background's columns (or its amplitude is zero)."""
    k = fit.n_lines
    theta, jacobian = fit.theta, fit.jacobian
    n_background = fit.size - 4 * k - len(fit.gauss)
    background = jacobian[:, 4 * k: 4 * k + n_background]
    signal = jacobian[:, 4 * j + 2] * theta[4 * j + 2] + jacobian[:, 4 * j + 3] * theta[4 * j + 3]
    whole = float(signal @ signal)
    if background.shape[1]:
        signal = signal - background @ np.linalg.lstsq(background, signal, rcond=None)[0]
    energy = float(signal @ signal)
    amplitude = math.hypot(theta[4 * j + 2], theta[4 * j + 3])
    own = list(range(4 * j, 4 * j + 4)) + list(range(4 * k, 4 * k + n_background))
    if j in fit.gauss:
        own.append(fit.size - len(fit.gauss) + fit.gauss.index(j))
    covariance = _model.covariance_from_jacobian(jacobian[:, own], 1.0)
    gradient = np.array([theta[4 * j + 2], theta[4 * j + 3]]) / max(amplitude, 1e-300)
    amplitude_variance = float(gradient @ covariance[2:4, 2:4] @ gradient)
    if not (amplitude > 0 and energy > _RCOND * whole and amplitude_variance > 0):
        return math.inf
    return energy * amplitude_variance / amplitude ** 2


def _fit_start(setting, fit: _Fit):
    """The start (f, g, rate, gauss, spread) of the optimum `fit`."""
    k = fit.n_lines
    theta = fit.theta
    index = _model.background_rate_index(k, setting.kind)
    rate = theta[index] if index is not None else None
    spread = list(theta[len(theta) - len(fit.gauss):]) if fit.gauss else []
    return ([theta[4 * j] for j in range(k)], [theta[4 * j + 1] for j in range(k)], rate,
            tuple(fit.gauss), spread)


def _noise_model(residual: np.ndarray):
    """Autoregressive coefficients (phi_1 ... phi_p) of `residual`, or None when it is white.

    Yule-Walker equations solved by the Levinson-Durbin recursion for orders p up to
    MAX_NOISE_ORDER, the order of lowest BIC (N ln s2_p + p ln N, s2_p the innovation
    variance); white unless that order is above 0 and the likelihood ratio
    N ln(s2_0 / s2_p) exceeds the chi-square quantile of p degrees of freedom at
    1 - WHITENESS_LEVEL (for white noise the recursion then picks an order above 0 in about
    one trace in a million).
    """
    n = len(residual)
    r = residual - residual.mean()
    order_max = min(MAX_NOISE_ORDER, n // 8)
    acov = np.array([float(r[: n - lag] @ r[lag:]) for lag in range(order_max + 1)]) / n
    if not acov[0] > 0:
        return None
    variances, models = [acov[0]], [np.empty(0)]
    phi = np.empty(0)
    variance = acov[0]
    for p in range(1, order_max + 1):
        reflection = (acov[p] - phi @ acov[p - 1:0:-1]) / variance
        if not abs(reflection) < 1:
            break
        phi = np.concatenate((phi - reflection * phi[::-1], [reflection]))
        variance *= 1.0 - reflection**2
        variances.append(variance)
        models.append(phi)
    bic = [n * math.log(v) + p * math.log(n) for p, v in enumerate(variances)]
    order = int(np.argmin(bic))
    if order == 0:
        return None
    ratio = n * math.log(variances[0] / variances[order])
    if ratio <= chi2.ppf(1.0 - WHITENESS_LEVEL, order):
        return None
    return models[order]


def _unit_columns(setting, fit: _Fit) -> tuple[np.ndarray, np.ndarray]:
    """The columns of `fit`'s Jacobian, each scaled to unit norm (a zero column kept), and
    its residual: what the restricted likelihood of a noise model is taken over."""
    _, jac = _model.model_jacobian(setting.n, fit.theta, fit.n_lines, setting.kind,
                                   gauss=fit.gauss, pump=setting.pump)
    norms = np.linalg.norm(jac, axis=0)
    norms[norms == 0] = 1.0
    return jac / norms, setting.y - setting.model(fit)


def _filtered_projection(setting, phi: np.ndarray, columns: np.ndarray,
                         residual: np.ndarray) -> tuple[float, np.ndarray]:
    """Under the autoregressive noise model `phi`: RSS_a, the least squares of the filtered
    residual on the filtered columns, and the R factor of those columns (J_a = Q R)."""
    filtered = replace(setting, whiten=np.concatenate(([1.0], -phi))).filtered
    q, r = np.linalg.qr(filtered(columns))
    target = filtered(residual)
    left = target - q @ (q.T @ target)
    return float(left @ left), r


def _restricted_noise_model(setting, fit: _Fit, start) -> np.ndarray:
    """The autoregressive coefficients of the noise under the model of `fit`, by restricted
    (residual) maximum likelihood, from the Yule-Walker estimate `start` (same order).

    The residual of a least-squares fit, r = (I - H) e to first order (H the hat matrix of
    the Jacobian J), has lost the noise along the model's columns: the lines' own
    frequencies and the background's low end. A noise spectrum estimated from r, as
    Yule-Walker's, is too low exactly where the lines are, and so are the sigmas of the
    lines fitted under it: on simulated lab traces of silica-isolated at 3 um (145 samples
    fitted, a 1 GHz detector) its AR(2) spectrum at the 131 MHz line was 0.54-0.95 of the
    noise's, and the stated sigmas 0.70-0.76 of the Cramer-Rao bound of that noise while
    the errors scattered at the bound. The restricted likelihood (Harville 1977, JASA 72,
    320; Cooper & Thompson 1977, Biometrika 64, 625, for time series) of the noise
    parameters is the likelihood of the residual's contrasts, which integrates the
    linearised model y = J b + e out: for the AR(p) filter a(q) = 1 - sum_i phi_i q^-i,
    conditional on the first p samples, the innovation variance profiled out,

        l_R(phi) = -(N - p - P) / 2 ln RSS_a(phi) - 1/2 ln det(J_a^T J_a),

    J_a and r_a the columns and the residual through the filter (first p samples left
    out), RSS_a the least squares of r_a on J_a. It is maximised over the stationary region
    (Nelder-Mead, the roots of z^p - sum phi_i z^(p-i) inside the unit circle): the
    ln det term is what accounts for the noise the fitted columns took. A start outside
    the stationary region is returned as it is.
    """
    start = np.asarray(start, dtype=float)
    columns, residual = _unit_columns(setting, fit)
    order, size = len(start), len(residual)
    dof = size - order - columns.shape[1]
    if dof < 1:
        return start

    def stationary(phi):
        return bool(np.all(np.abs(np.roots(np.concatenate(([1.0], -phi)))) < 1.0))

    def objective(phi):
        if not stationary(phi):
            return math.inf
        rss, r = _filtered_projection(setting, phi, columns, residual)
        diagonal = np.abs(np.diag(r))
        if not (rss > 0 and np.all(diagonal > 0)):
            return math.inf
        return 0.5 * dof * math.log(rss) + float(np.sum(np.log(diagonal)))

    if not math.isfinite(objective(start)):
        return start
    result = minimize(objective, start, method="Nelder-Mead",
                      options={"xatol": 1e-4, "fatol": 1e-8, "maxiter": 400})
    best = np.asarray(result.x, dtype=float)
    return best if objective(best) <= objective(start) else start


def _noise_model_inflation(setting, fit: _Fit) -> np.ndarray:
    """Factor (>= 1, shape (P,)) on the standard deviation of each parameter of `fit` for the
    uncertainty of the autoregressive noise model it is stated under (``setting.whiten``).

    The sigmas of a fit under an estimated noise model are those of its noise spectrum at
    each parameter's columns (a line's frequency): sd_i(phi) = s(phi) sqrt([(J_a^T
    J_a)^-1]_ii), s^2(phi) = RSS_a(phi) / (N - p - P) the restricted likelihood's profiled
    innovation variance (:func:`_restricted_noise_model`, whose notation this is). From a
    short record that spectrum is itself uncertain: by the delta method

        var(ln sd_i) = g_i^T C_phi g_i + 1 / (2 (N - p - P)),     g_i = d ln sd_i / d phi,

    C_phi the inverse Hessian of the negative restricted log-likelihood -l_R(phi) at phi
    (central differences, step 1e-3), the second term the innovation variance's own
    chi-square spread. A sigma whose square scatters as a chi-square of nu = 1 / (2
    var(ln sd)) degrees of freedom makes the error over it a Student t of nu degrees of
    freedom, whose standard deviation is sqrt(nu / (nu - 2)) times the Gaussian one: that is
    the factor (nu at least NOISE_MODEL_MIN_DOF). Measured on simulated lab traces of
    silica-isolated at 3 um (145 samples, the 1 GHz detector's band-limited noise, an AR(2)
    model): the stated sigma of the 131 MHz line (3.5 periods in the record) scattered by
    0.24 of its mean from draw to draw while its errors were within 3 % of the estimator's
    linearised standard deviation under the true noise; nu was about 13 there (factor 1.09)
    and about 60 at the 1.14 GHz line (factor 1.02). Where the Hessian is not positive
    definite (a noise model at the edge of the stationary region) every factor is that of
    NOISE_MODEL_MIN_DOF.
    """
    phi = -np.asarray(setting.whiten[1:], dtype=float)
    columns, residual = _unit_columns(setting, fit)
    order, size = len(phi), columns.shape[1]
    dof = len(residual) - order - size
    ceiling = math.sqrt(NOISE_MODEL_MIN_DOF / (NOISE_MODEL_MIN_DOF - 2.0))
    if dof < 1 or size == 0:
        return np.full(size, ceiling)

    def evaluate(coefficients):
        """(-l_R, ln sd of every parameter) under the noise model `coefficients`."""
        rss, r = _filtered_projection(setting, coefficients, columns, residual)
        diagonal = np.abs(np.diag(r))
        if not (rss > 0 and np.all(diagonal > _RCOND * np.max(diagonal))):
            return math.nan, np.full(size, math.nan)
        inverse = np.linalg.solve(r, np.eye(size))
        log_sd = 0.5 * math.log(rss / dof) + np.log(np.linalg.norm(inverse, axis=1))
        return 0.5 * dof * math.log(rss) + float(np.sum(np.log(diagonal))), log_sd

    step = 1e-3
    value, _ = evaluate(phi)
    hessian = np.empty((order, order))
    gradient = np.empty((order, size))
    unit = np.eye(order) * step
    for i in range(order):
        up, log_up = evaluate(phi + unit[i])
        down, log_down = evaluate(phi - unit[i])
        gradient[i] = (log_up - log_down) / (2.0 * step)
        hessian[i, i] = (up - 2.0 * value + down) / step**2
        for j in range(i):
            corners = [evaluate(phi + a * unit[i] + b * unit[j])[0]
                       for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
            hessian[i, j] = hessian[j, i] = (corners[0] - corners[1] - corners[2]
                                             + corners[3]) / (4.0 * step**2)
    if not (np.all(np.isfinite(hessian)) and np.all(np.isfinite(gradient))):
        return np.full(size, ceiling)
    try:
        cholesky = np.linalg.cholesky(hessian)
    except np.linalg.LinAlgError:
        return np.full(size, ceiling)
    spread = np.linalg.solve(cholesky, gradient)
    variance = np.sum(spread**2, axis=0) + 1.0 / (2.0 * dof)
    nu = np.maximum(1.0 / (2.0 * variance), NOISE_MODEL_MIN_DOF)
    return np.sqrt(nu / (nu - 2.0))


def _detector_choice(setting, fit: _Fit, detection):
    """(choice, blocks, a cache) of the detector's noise model (a two-pole low pass of white
    noise, :mod:`._detector_noise`) for the sigmas of `fit`, or None where the
    autoregressive model of `setting` stays (it beats the detector's by more than
    :data:`~monofit.extraction._detector_noise.AR_EVIDENCE` in the restricted likelihood's
    BIC over the fit's residual and the pre-trigger record, the residual is not the noise
    of the pre-trigger record, or the record is too long:
    :func:`~monofit.extraction._detector_noise.choose_noise_model`).

    Blocks: the fit's unit columns and residual (unfiltered), and where the trace has a
    pre-trigger record (:func:`_pretrigger`) its samples (normalised as the fitted ones)
    with a constant their only column: pure noise, whose offset is the only unknown."""
    blocks = [_unit_columns(setting, fit)]
    if detection.pretrigger is not None:
        samples = (detection.pretrigger[-_detector_noise.DETECTOR_MAX_SAMPLES:]
                   - detection.offset) / detection.scale
        blocks.append((np.full((len(samples), 1), 1.0 / math.sqrt(len(samples))), samples))
    phi = -np.asarray(setting.whiten[1:], dtype=float)
    choice = _detector_noise.choose_noise_model(blocks, phi)
    # The covariance is that of one fit under one model whichever method asks for it
    # (DETECTOR_METHODS): kept once computed.
    return None if choice is None else (choice, blocks, {})


def _detector_covariance(detector, setting, fit: _Fit) -> np.ndarray:
    """Covariance of the parameters of `fit` (the least squares through the filter of
    `setting`) under the detector's noise model `detector` (:func:`_detector_choice`),
    times the factor of that model's own uncertainty
    (:func:`monofit.extraction._detector_noise.inflation`)."""
    choice, blocks, kept = detector
    if id(fit) not in kept:
        covariance = covariance_under(fit.jacobian, setting.whiten, choice.autocovariance())
        factors = _detector_noise.inflation(blocks, choice, fit.jacobian, setting.whiten,
                                            NOISE_MODEL_MIN_DOF)
        kept.clear()
        kept[id(fit)] = (fit, covariance * np.outer(factors, factors))
    return kept[id(fit)][1].copy()


def _pretrigger(head: np.ndarray, pump: int) -> np.ndarray | None:
    """The samples of `head` (the trace before the fit's start) before the pump's rise:
    those more than 4 rise widths before the pump sample `pump` (the largest excursion
    from the median), the rise width the samples from where the excursion first exceeds
    half its peak to the peak; None when fewer than _MIN_SAMPLES remain. Four half-widths
    before the peak of a Gaussian edge its excursion is 2^-16 of the peak."""
    excursion = np.abs(head - np.median(head))
    level = 0.5 * excursion[pump]
    rise = pump
    while rise > 0 and excursion[rise - 1] > level:
        rise -= 1
    end = pump - 4 * (pump - rise + 1)
    if end < _MIN_SAMPLES or not np.all(np.isfinite(head[:end])):
        return None
    return np.array(head[:end], dtype=float)


def _clipped(values: np.ndarray) -> str:
    """A message when the trace sits at its largest or smallest value for at least
    CLIPPED_FRACTION of its samples (and 3): flat tops of a saturated detector or scope
    range, whose harmonics are no lines of the surface; else ''."""
    n = len(values)
    least = max(3, int(math.ceil(CLIPPED_FRACTION * n)))
    if values.max() == values.min():  # a constant trace is silent, not clipped
        return ""
    for name, extreme in (("largest", values.max()), ("smallest", values.min())):
        count = int(np.count_nonzero(values == extreme))
        if count >= least:
            return (f"the signal sits at its {name} value {float(extreme)!r} in {count} of {n} "
                    f"samples: clipped (a saturated detector or scope range)? The harmonics "
                    f"of a clipped line come out as lines")
    return ""


@dataclass(frozen=True, eq=False)
class _Detection:
    time: np.ndarray
    values: np.ndarray
    dt: float
    setting: _Setting
    rate0: float | None
    residual: np.ndarray
    frequency: np.ndarray
    power: np.ndarray
    window_energy: float
    peaks: np.ndarray
    noise_power: float
    scale: float
    offset: float
    #: Samples before the pump's rise (:func:`_pretrigger`), unnormalised, or None.
    pretrigger: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class DetectionSpectrum:
    """The spectrum :func:`extract_lines` detects lines in, in physical units.

    The trace (from ``start_s`` on) less its mean, divided by its standard deviation
    ``scale``, less the initial background (step 1 of :func:`extract_lines`), Hann-windowed
    and zero-padded; powers are multiplied back by ``scale**2``.

    Attributes
    ----------
    frequency_Hz : ndarray, shape (M,)
        0 to the Nyquist frequency (Hz).
    power : ndarray, shape (M,)
        ``|FFT|^2`` of the windowed, padded, background-free signal (signal units squared).
    noise_power : float
        Mean noise power per bin, median(power in the band) / ln 2 (signal units squared).
    threshold : float
        Power above which a local maximum in the band is a detected line (the false-alarm
        threshold, signal units squared) where the noise is white; raised where the local
        noise level is more than 3 times the band's (step 2 of the extraction).
    band_Hz : tuple of float
        (f_min, f_max) searched (Hz).
    peaks_Hz : ndarray, shape (D,)
        Frequencies (Hz) of the detected peaks, strongest first.
    background_removed : ndarray, shape (N,)
        The signal whose spectrum this is, before the window (signal units).
    time_s : ndarray, shape (N,)
        Its sample times (s).
    """

    frequency_Hz: np.ndarray
    power: np.ndarray
    noise_power: float
    threshold: float
    band_Hz: tuple
    peaks_Hz: np.ndarray
    background_removed: np.ndarray
    time_s: np.ndarray


def detection_spectrum(
    time_s,
    signal,
    *,
    background: str = "exponential",
    start_s: float | None = None,
    f_min_Hz: float | None = None,
    f_max_Hz: float | None = None,
    pad_factor: int = 8,
    false_alarm: float = 0.01,
) -> DetectionSpectrum:
    """The windowed, zero-padded, background-free spectrum :func:`extract_lines` detects
    lines in (its steps 1 and 2, the same code), with the detection threshold and the
    detected peaks. Arguments as :func:`extract_lines` (the same defaults).

    Raises
    ------
    ValueError
        An argument is malformed (the message names it).
    """
    detection = _detect(time_s, signal, background, start_s, f_min_Hz, f_max_Hz, pad_factor,
                        false_alarm)
    dt, scale, band = detection.dt, detection.scale, detection.setting.band
    threshold = detection_threshold(detection.noise_power, band, len(detection.time),
                                    false_alarm)
    return DetectionSpectrum(
        frequency_Hz=detection.frequency / dt, power=detection.power * scale**2,
        noise_power=detection.noise_power * scale**2, threshold=threshold * scale**2,
        band_Hz=(band[0] / dt, band[1] / dt), peaks_Hz=np.asarray(detection.peaks) / dt,
        background_removed=detection.residual * scale, time_s=detection.time)


def _detect(time_s, signal, background, start_s, f_min_Hz, f_max_Hz, pad_factor,
            false_alarm) -> _Detection:
    """Steps (1) and (2) of :func:`extract_lines` (which see for the arguments)."""
    pump_s, pretrigger = None, None
    if start_s is not None:
        if isinstance(start_s, bool) or not (
                isinstance(start_s, (int, float, np.integer, np.floating))
                and math.isfinite(start_s)):
            raise ValueError(f"`start_s` must be a finite number, got {start_s!r}")
        time = np.asarray(time_s, dtype=float)
        if time.ndim == 1 and np.shape(signal) == time.shape:
            kept = time >= start_s
            if np.count_nonzero(kept) < _MIN_SAMPLES:
                raise ValueError(f"`start_s` = {start_s!r} s leaves fewer than {_MIN_SAMPLES} "
                                 f"samples")
            before = np.flatnonzero(~kept)
            if before.size:  # the pump: the largest excursion before the start
                head = np.asarray(signal, dtype=float)[: before[-1] + 2]
                pump_index = int(np.argmax(np.abs(head - np.median(head))))
                pump_s = float(time[pump_index])
                pretrigger = _pretrigger(head, pump_index)
            time_s, signal = time[kept], np.asarray(signal)[kept]
    time, values, dt = _validate(time_s, signal)
    if background not in _model.BACKGROUNDS:
        backgrounds = sorted([*_model.BACKGROUNDS, "auto"])
        raise ValueError(f"`background` must be one of {backgrounds}, got {background!r}")
    if not 0 < false_alarm < 1:
        raise ValueError(f"`false_alarm` must lie in (0, 1), got {false_alarm!r}")
    if (isinstance(pad_factor, bool) or not isinstance(pad_factor, (int, np.integer))
            or pad_factor < 1):
        raise ValueError(f"`pad_factor` must be a positive integer, got {pad_factor!r}")
    n_samples = len(time)
    record = n_samples * dt
    f_lo = (2.0 / record if f_min_Hz is None else float(f_min_Hz)) * dt
    f_hi = (0.5 / dt - 2.0 / record if f_max_Hz is None else float(f_max_Hz)) * dt
    if not 0 < f_lo < f_hi <= 0.5:
        raise ValueError(f"the band `f_min_Hz`, `f_max_Hz` = {f_lo / dt!r}, {f_hi / dt!r} Hz "
                         f"must satisfy 0 < f_min < f_max <= Nyquist ({0.5 / dt!r} Hz)")

    n = np.arange(n_samples, dtype=float)
    offset, scale, y = _normalise(values, background != "none")
    pump = 1.0 if pump_s is None else max((time[0] - pump_s) / dt, 1.0)
    setting = _Setting(n, y, _model.FIT_FORM[background], (f_lo, f_hi),
                       rate_max=2.0 * np.pi * f_lo, dt=dt, pump=pump)

    rate0, bg_model = _initial_background(setting)
    residual = y - bg_model
    frequency, power, window_energy = spectrum(residual, pad_factor)
    peaks, noise_power = detect_peaks(frequency, power, window_energy, (f_lo, f_hi), n_samples,
                                      false_alarm)
    return _Detection(time, values, dt, setting, rate0, residual, frequency, power,
                      window_energy, peaks, noise_power, scale, offset, pretrigger)


def _normalise(values: np.ndarray, centre: bool):
    """(offset, scale, y): y = (values - offset) / scale of unit standard deviation, offset
    the mean (0 without `centre`). Mean and spread are taken of the values divided by their
    largest magnitude first: a trace of order 1e200 (whose squares overflow) or 1e-300
    (whose squares underflow to zero) gives the same y as one of order 1, to rounding."""
    peak = float(np.max(np.abs(values)))
    if peak == 0.0:
        return 0.0, 1.0, values.copy()
    unit = values / peak
    mean = float(np.mean(unit)) if centre else 0.0
    spread = float(np.std(unit - mean))
    if spread == 0.0:  # a constant trace: nothing but its offset
        return mean * peak, 1.0, np.zeros_like(values)
    return mean * peak, spread * peak, (unit - mean) / spread


@dataclass
class _Fit:
    theta: np.ndarray
    n_lines: int
    rss: float
    jacobian: np.ndarray
    success: bool
    message: str
    #: Indices of the lines with a Gaussian envelope factor (their s after the background).
    gauss: tuple = ()
    #: Residual (of the whitened samples), shape (n_eff,).
    residual: np.ndarray | None = None

    @property
    def size(self) -> int:
        return len(self.theta)


@dataclass
class _Setting:
    n: np.ndarray
    y: np.ndarray
    kind: str
    band: tuple
    rate_max: float
    #: Whitening filter ``[1, -phi_1, ..., -phi_p]`` of an autoregressive noise model, or
    #: None (white noise): residuals and Jacobian are filtered by it and its first p
    #: samples (whose filter lacks their past) left out.
    whiten: np.ndarray | None = None
    #: Sampling interval (s), for messages only.
    dt: float = 1.0
    #: Samples from the pump to t0 (the ``"thermal"`` background's time origin), >= 1.
    pump: float = 1.0
    #: The optima of the starts refined so far under this setting (:meth:`refine`).
    _fits: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_eff(self) -> int:
        """Samples in the residual: N less the noise model's order."""
        return len(self.n) - (0 if self.whiten is None else len(self.whiten) - 1)

    def filtered(self, x: np.ndarray) -> np.ndarray:
        """`x` (shape (N,) or (N, P)) through the whitening filter, shape (n_eff, ...)."""
        if self.whiten is None:
            return x
        # The FIR filter written out, out_i = sum_l w_l x_(i+p-l) for i = 0 ... N - p - 1
        # (lfilter's valid part; lfilter along axis 0 of a Jacobian loops over its columns
        # in Python, 0.29 ms against 0.07 ms for 2000 x 21).
        order = len(self.whiten) - 1
        size = len(x)
        out = self.whiten[0] * x[order:]
        for lag in range(1, order + 1):
            out = out + self.whiten[lag] * x[order - lag: size - lag]
        return out

    def pinned(self, theta, k) -> list[tuple[str, str]]:
        """(kind, description) of each of the `k` lines of `theta` that sits at a bound of
        :meth:`refine` (kind ``"edge"``, ``"growing"`` or ``"fast"``; within
        _PINNED / N): a frequency at an edge of the band (a step or the background's
        misfit, not a line) or a decay rate at -1 / N per sample (a line growing faster than
        the record allows, its width and sigma meaningless) or at its upper bound."""
        size = len(self.n)
        tolerance = _PINNED / size
        found = []
        for j in range(k):
            f, g = theta[4 * j], theta[4 * j + 1]
            if f - self.band[0] < tolerance or self.band[1] - f < tolerance:
                found.append(("edge", f"a line at the edge of the band searched "
                                      f"({f / self.dt:.6g} Hz)"))
            elif g + 1.0 / size < tolerance:
                found.append(("growing", f"a line at {f / self.dt:.6g} Hz growing faster than "
                                         f"the record allows (fwhm_Hz at the bound "
                                         f"-1/(pi N dt) = "
                                         f"{-1.0 / (math.pi * size * self.dt):.3g} Hz)"))
            elif _MAX_DECAY_PER_SAMPLE - g < tolerance:
                found.append(("fast", f"a line at {f / self.dt:.6g} Hz decaying within a "
                                      f"sample"))
        return found

    def refine(self, f, g, rate, gauss=(), spread=()) -> _Fit:
        """Least squares of K lines (start f, g; the lines of index in `gauss` with a
        Gaussian envelope factor, start `spread`) plus the background (start rate).

        A start refined before under this setting gives the fit it gave then: the least
        squares is a deterministic function of its start, and the ladder, the choice of
        the model and its drop tests ask for some starts more than once (the K - 1 optimum
        less a line is often a fit of the ladder's). Only the optimum is kept (a few
        numbers: the N x P Jacobians of every fit of a long record would not fit in
        memory); its residual and Jacobian are evaluated again, the same bits."""
        gauss = tuple(int(j) for j in gauss)
        key = (np.asarray(f, dtype=float).tobytes(), np.asarray(g, dtype=float).tobytes(),
               None if rate is None else float(rate), gauss,
               np.asarray(spread, dtype=float).tobytes())
        if key in self._fits:
            theta, success, message = self._fits[key]
            return self._fit_at(theta, len(f), gauss, success, message)
        fit = self._refine(f, g, rate, gauss, spread)
        if fit.size:
            self._fits[key] = (fit.theta, fit.success, fit.message)
        return fit

    def _fit_at(self, theta, k, gauss, success, message) -> _Fit:
        """The fit of `k` lines at the optimum `theta`: its residual and Jacobian (through
        the whitening filter) evaluated there."""
        value, jac = _model.grid_model_jacobian(len(self.n), theta, k, self.kind,
                                                gauss=gauss, pump=self.pump)
        fun = self.filtered(value - self.y)
        return _Fit(theta, k, float(fun @ fun), self.filtered(jac), success, message, gauss,
                    np.array(fun))

    def _refine(self, f, g, rate, gauss, spread) -> _Fit:
        """:meth:`refine` of a start not refined before."""
        k = len(f)
        gauss = tuple(int(j) for j in gauss)
        f = np.clip(np.asarray(f, dtype=float), self.band[0] * (1 + 1e-9),
                    self.band[1] * (1 - 1e-9))
        g = np.clip(np.asarray(g, dtype=float), 0.0, _MAX_DECAY_PER_SAMPLE * (1 - 1e-9))
        if rate is not None and self.kind == "decay":
            rate = float(np.clip(rate, 0.0, self.rate_max * (1 - 1e-9)))
        line_spread = np.zeros(k)
        line_spread[list(gauss)] = spread
        design = _model.linear_design(self.n, f, g, self.kind, rate, line_spread, self.pump)
        target = self.filtered(self.y)
        linear = (np.linalg.lstsq(self.filtered(design), target, rcond=None)[0]
                  if design.shape[1] else [])
        theta0 = _model.pack(f, g, linear, self.kind, rate, spread)
        if theta0.size == 0:
            return _Fit(theta0, 0, float(target @ target), np.empty((self.n_eff, 0)), True,
                        "no parameters", (), target)
        lower = np.full(theta0.size, -np.inf)
        upper = np.full(theta0.size, np.inf)
        for j in range(k):
            lower[4 * j: 4 * j + 2] = self.band[0], -1.0 / len(self.n)
            upper[4 * j: 4 * j + 2] = self.band[1], _MAX_DECAY_PER_SAMPLE
        if self.kind == "decay":
            lower[4 * k + 2], upper[4 * k + 2] = -self.rate_max, self.rate_max
        cache = {}

        def evaluate(theta):
            key = theta.tobytes()
            if key not in cache:
                cache.clear()
                cache[key] = _model.grid_model_jacobian(len(self.n), theta, k, self.kind,
                                                        gauss=gauss, pump=self.pump)
            return cache[key]

        def point(theta):
            value, jac = evaluate(theta)
            return self.filtered(value - self.y), self.filtered(jac)

        problem = _Reduced(point) if self.n_eff > theta0.size + 1 else _Plain(point)
        residual, jacobian = problem.residual, problem.jacobian

        # Levenberg-Marquardt (MINPACK) without bounds first: fast, and at an interior
        # optimum the bounds do not matter. If a line lands out of the band or grows
        # (decay below -1/N per sample), or the background rate leaves [-rate_max,
        # rate_max], the bounded trust-region method starts from the clipped point. A
        # start whose background rate is already at rate_max (the warm start of a fit
        # whose rate was pinned there) goes to the bounded method at once: the unbounded
        # one would only carry the rate out again, spending its budget (on the tungsten
        # traces of PyTGS, 60-70 % of the evaluations), and its end point is a worse start
        # than the warm one. A slightly negative decay (an undamped line) is kept: the
        # estimate stays unbiased and its uncertainty covers zero.
        budget = 50 * (k + 2 + len(gauss))
        result = None
        if not self.at_rate_bound(theta0, k):
            with np.errstate(over="ignore", invalid="ignore"):
                result = least_squares(residual, theta0, jac=jacobian, method="lm",
                                       x_scale="jac", ftol=1e-10, xtol=1e-10, gtol=1e-10,
                                       max_nfev=budget)
            finite = bool(np.all(np.isfinite(result.x)) and np.isfinite(result.cost))
        if result is None or not (finite and self.acceptable(result.x, k)):
            start = np.clip(result.x if result is not None and finite else theta0, lower,
                            upper)
            inside = np.where(np.isfinite(upper - lower), 1e-9 * (upper - lower), 0.0)
            start = np.clip(start, lower + inside, upper - inside)
            # The trust region's subproblem solved exactly (SVD of the N x P Jacobian, P <=
            # 27): the iterative LSMR solves it only approximately, and its steps stalled
            # (the evaluation budget spent, the optimum not reached) on the fits whose
            # background rate or a line's frequency sits at its bound.
            result = least_squares(residual, start, jac=jacobian, bounds=(lower, upper),
                                   method="trf", x_scale="jac", tr_solver="exact",
                                   ftol=1e-10, xtol=1e-10, gtol=1e-10, max_nfev=budget)
        if not np.all(np.isfinite(result.x)):
            raise RuntimeError("least squares diverged")
        fun, jacobian = point(result.x)
        rss = float(fun @ fun)
        return _Fit(result.x, k, rss, jacobian, bool(result.success), str(result.message),
                    gauss, np.array(fun))

    def at_rate_bound(self, theta, k) -> bool:
        """Whether the exponential background's rate of `theta` (`k` lines) starts at its
        bound rate_max (a warm start from a fit whose rate was pinned there)."""
        if self.kind != "decay":
            return False
        return abs(theta[4 * k + 2]) >= self.rate_max * (1 - 1e-6)

    def model(self, fit: _Fit) -> np.ndarray:
        """The model signal of `fit` at every sample (unfiltered)."""
        return _model.grid_model_jacobian(len(self.n), fit.theta, fit.n_lines, self.kind,
                                          jacobian=False, gauss=fit.gauss, pump=self.pump)[0]

    def acceptable(self, theta, k) -> bool:
        """Whether an unbounded optimum may stand (see :meth:`refine`)."""
        f, g = theta[0: 4 * k: 4], theta[1: 4 * k: 4]
        ok = bool(np.all((f > self.band[0]) & (f < self.band[1]) & (g > -1.0 / len(self.n))
                         & (g < _MAX_DECAY_PER_SAMPLE)))
        if self.kind == "decay":
            ok = ok and abs(theta[4 * k + 2]) <= self.rate_max
        return ok


class _Plain:
    """The least squares of residual r(theta), shape (M,), and Jacobian J(theta), shape
    (M, P), as they are: `point` (theta -> (r, J))."""

    def __init__(self, point):
        self.point = point

    def residual(self, theta):
        return self.point(theta)[0]

    def jacobian(self, theta):
        return self.point(theta)[1]


class _Reduced(_Plain):
    """The same least squares in P + 1 rows: at each theta, with J = Q R (Householder QR,
    Q of M x M, R of P x P upper triangular on top),

        residual:  [ (Q^T r)_1 ... (Q^T r)_P,  ||(Q^T r)_(P+1 ... M)|| ],
        Jacobian:  [ R ; 0 ].

    What the solvers take from a point is unchanged: the sum of squares (Q orthogonal:
    ||r||^2 = sum of the squares above), the gradient J^T r = R^T (Q^T r)_(1 ... P), the
    column norms of J (those of R: ``x_scale="jac"``) and ||J p|| = ||R p|| of any step p,
    hence the Gauss-Newton and trust-region steps, their predicted reductions and every
    test of convergence. So MINPACK's Levenberg-Marquardt and scipy's trust-region
    reflective method take the same steps, to rounding, as on the M rows: but each one
    factors a (P + 1) x P matrix, not an M x P one (MINPACK's unblocked QR with pivoting,
    an M x P SVD for ``tr_solver="exact"``), and the one QR of M x P per point is LAPACK's
    (dgeqrf, then dormqr for Q^T r: 0.15 ms against 1.1 ms for the SVD at 1687 x 19 on one
    thread). Used where M > P + 1 (else there is nothing to reduce). Both the
    residual and the Jacobian are of the point theta, so a solver may ask for them in any
    order (the last point is kept). A point whose residual or Jacobian is not finite
    gives a residual of NaN, which both solvers refuse as a step."""

    def __init__(self, point):
        super().__init__(point)
        self._key, self._value = None, None

    def _at(self, theta):
        key = theta.tobytes()
        if key != self._key:
            r, jac = self.point(theta)
            size = jac.shape[1]
            if np.all(np.isfinite(r)) and np.all(np.isfinite(jac)):
                factor, tau, _, _ = lapack.dgeqrf(jac)
                rotated, _, _ = lapack.dormqr("L", "T", factor, tau, r[:, None],
                                              lwork=64)
                residual = np.empty(size + 1)
                residual[:size] = rotated[:size, 0]
                residual[size] = np.linalg.norm(rotated[size:, 0])
                triangle = np.zeros((size + 1, size))
                triangle[:size] = np.triu(factor[:size])
            else:
                residual = np.full(size + 1, np.nan)
                triangle = np.zeros((size + 1, size))
            self._key, self._value = key, (residual, triangle)
        return self._value

    def residual(self, theta):
        return self._at(theta)[0]

    def jacobian(self, theta):
        return self._at(theta)[1]


def _weakest(fit: _Fit, n_samples: int) -> float:
    """Smallest amplitude significance a / sigma_a of the lines of `fit`."""
    variance = fit.rss / max(n_samples - fit.size, 1)
    covariance = _model.covariance_from_jacobian(fit.jacobian, variance)
    values, line_covariance = _model.physical_lines(fit.theta, covariance, fit.n_lines, 1.0)
    sigma = np.sqrt(np.maximum(np.diag(line_covariance)[2::4], 1e-300))
    return float(np.min(values[:, 2] / sigma))


def _initial_background(setting: _Setting):
    """Background start: rate on a grid, offset and amplitude by linear least squares."""
    n, y = setting.n, setting.y
    if setting.kind == "none":
        return None, np.zeros_like(y)
    if setting.kind == "constant":
        return None, np.full_like(y, y.mean())
    best = None
    if setting.kind == "thermal":  # rho: beta = rho^2 from 0.01 / (N + m) to 10 / m
        grid = np.sqrt(np.geomspace(0.01 / (len(n) + setting.pump), 10.0 / setting.pump, 24))
    else:
        grid = np.geomspace(0.05 / len(n), setting.rate_max, 24)
    for rate in grid:
        design = _model.linear_design(n, [], [], setting.kind, rate, pump=setting.pump)
        coef, *_ = np.linalg.lstsq(design, y, rcond=None)
        fitted = design @ coef
        rss = float(np.sum((y - fitted) ** 2))
        if best is None or rss < best[0]:
            best = (rss, rate, fitted)
    return best[1], best[2]


def _pencil_start(setting, basis, residual, k, peaks, rate):
    """K lines from the matrix pencil of order 2K + 2 (two poles spare for what is left of
    the background), strongest first; detected spectral peaks fill any shortfall."""
    poles = pencil_poles(basis, 2 * k + 2)
    f = np.angle(poles) / (2.0 * np.pi)
    with np.errstate(divide="ignore"):  # a zero pole (a silent signal) decays at once
        g = -np.log(np.abs(poles))
    keep = (f > setting.band[0]) & (f < setting.band[1]) & (g < _MAX_DECAY_PER_SAMPLE)
    f, g = f[keep], np.maximum(g[keep], 0.0)
    if len(f):
        design = _model.linear_design(setting.n, f, g, "none")
        coef = np.linalg.lstsq(design, residual, rcond=None)[0].reshape(-1, 2)
        energy = np.hypot(coef[:, 0], coef[:, 1]) ** 2 / np.maximum(2.0 * g, 1.0 / len(setting.n))
        order = np.argsort(energy)[::-1][:k]
        f, g = list(f[order]), list(g[order])
    else:
        f, g = [], []
    for peak in peaks:
        if len(f) >= k:
            break
        if all(abs(peak - other) > 1.0 / len(setting.n) for other in f):
            f.append(peak)
            g.append(1.0 / len(setting.n))
    if len(f) < k:
        return None, None, None, (), ()
    return f, g, rate, (), ()


def _residual_start(setting, previous: _Fit, pad_factor):
    """The K - 1 optimum plus one line at the strongest peak of its residual's spectrum."""
    frequency, power, _ = spectrum(setting.y - setting.model(previous), pad_factor)
    inside = (frequency > setting.band[0]) & (frequency < setting.band[1])
    f_new = frequency[inside][np.argmax(power[inside])]
    f, g, rate, gauss, spread = _fit_start(setting, previous)
    return f + [f_new], g + [1.0 / len(setting.n)], rate, gauss, spread


def _line_fit(fit: _Fit, setting, k, dt, t0, scale, offset, n_detected, n_candidates,
              criterion, scores, noise=(), uncertainty="white", detector=None) -> LineFit:
    n_samples = len(setting.n)
    dof = max(setting.n_eff - fit.size, 1)
    variance = fit.rss / dof
    under_detector = detector is not None and uncertainty in DETECTOR_METHODS
    if under_detector:
        covariance = _detector_covariance(detector, setting, fit)
    else:
        covariance = parameter_covariance(fit.jacobian, fit.residual, dof, uncertainty)
    if noise and not under_detector:
        factors = _noise_model_inflation(setting, fit)
        covariance = covariance * np.outer(factors, factors)
    theta = fit.theta
    # Amplitudes carry the signal's scale, applied after the propagation: a trace of order
    # 1e200 has finite amplitudes and sigmas although the amplitude variances (1e400)
    # overflow to inf in `covariance`.
    values, line_covariance = _model.physical_lines(theta, covariance, k, dt, gauss=fit.gauss)
    units = np.tile([1.0, 1.0, scale, 1.0], k)
    sigma = (np.sqrt(np.maximum(np.diag(line_covariance), 0.0)) * units).reshape(k, 4)
    values[:, 2] *= scale
    with np.errstate(over="ignore"):
        line_covariance = line_covariance * np.outer(units, units)
    estimates = [
        LineEstimate(
            f_Hz=float(v[0]), sigma_Hz=float(e[0]), fwhm_Hz=float(v[1]),
            fwhm_sigma_Hz=float(e[1]), amplitude=float(v[2]), amplitude_sigma=float(e[2]),
            phase_rad=float(v[3]), phase_sigma_rad=float(e[3]),
            **_envelope_fields(theta, j, fit.gauss, dt),
        )
        for j, (v, e) in enumerate(zip(values, sigma))
    ]
    order = np.argsort(values[:, 0], kind="stable")
    index = (4 * order[:, None] + np.arange(4)).ravel()
    line_covariance = line_covariance[np.ix_(index, index)]
    start = 4 * k
    parameters = {}
    if setting.kind == "constant":
        parameters["offset"] = float(theta[start] * scale + offset)
    else:
        parameters["offset"] = float(offset)
    if setting.kind == "decay":
        d0, d1, rate = theta[start: start + 3]
        c0, c1, rate = _model.decay_to_exponential(d0, d1, rate, n_samples)
        parameters["offset"] = float(c0 * scale + offset)
        parameters["amplitude"] = float(c1 * scale)
        parameters["rate_per_s"] = float(rate / dt)
        parameters["value_at_t0"] = float(d0 * scale + offset)
        parameters["change_over_record"] = float(-d1 * scale)
    if setting.kind == "thermal":
        c0, c1, c2, rho = theta[start: start + 4]
        parameters["offset"] = float(c0 * scale + offset)
        parameters["erfc_amplitude"] = float(c1 * scale)
        parameters["diffusion_amplitude"] = float(c2 * scale)
        parameters["rate_per_s"] = float(rho * rho / dt)
        parameters["pump_to_t0_s"] = float(setting.pump * dt)
    kinds = {form: kind for kind, form in _model.FIT_FORM.items()}
    return LineFit(
        lines=tuple(estimates[i] for i in order),
        background=kinds[setting.kind],
        background_parameters=parameters,
        noise_sigma=float(math.sqrt(variance) * scale),
        n_detected=n_detected,
        n_candidates=n_candidates,
        n_rejected=n_candidates - k,
        criterion=criterion,
        scores=scores,
        covariance=line_covariance,
        success=fit.success,
        message=fit.message,
        time_origin_s=float(t0),
        sampling_interval_s=dt,
        _theta=theta,
        _scale=scale,
        _offset=offset,
        noise_ar=tuple(noise),
        _gauss=tuple(fit.gauss),
        _pump=setting.pump,
        uncertainty=uncertainty,
        _restate=lambda method: _line_fit(fit, setting, k, dt, t0, scale, offset, n_detected,
                                          n_candidates, criterion, scores, noise, method,
                                          detector),
        noise_cutoff_Hz=(detector[0].cutoff / dt) if under_detector else None,
        noise_pretrigger_samples=detector[0].pretrigger_samples if under_detector else 0,
    )


def _envelope_fields(theta, j, gauss, dt) -> dict:
    """The envelope keywords of :class:`LineEstimate` for line `j`."""
    if j not in gauss:
        return {}
    spread = abs(float(theta[len(theta) - len(gauss) + gauss.index(j)]))
    return {"envelope": "gaussian",
            "gaussian_time_s": dt / spread if spread > 0 else math.inf,
            "exponential_rate_per_s": float(theta[4 * j + 1]) / dt}
