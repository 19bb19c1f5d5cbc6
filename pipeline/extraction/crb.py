"""Cramer-Rao bound of damped sinusoids plus background in Gaussian noise, white or coloured.

The bound is the inverse of the Fisher information of the model of :mod:`._model` (the one
the estimator fits) at the true parameters, computed from its analytic Jacobian J. It is
what an unbiased estimator's covariance cannot beat, and what the tests and the benchmarks
compare the extraction's errors and stated uncertainties against.

White noise of variance sigma^2 (:func:`cramer_rao_bound`): F = J^T J / sigma^2.

Coloured noise (:func:`fit_cramer_rao`): stationary Gaussian noise of autocovariance
c_l = E[e_i e_(i+l)] has the N x N Toeplitz covariance Sigma_ij = c_|i-j| over the N samples
fitted, and the log-likelihood of the samples y = m(theta) + e is
-(1/2) (y - m)^T Sigma^-1 (y - m) + const, whose Fisher information is exactly

    F = J^T Sigma^-1 J = (L^-1 J)^T (L^-1 J),        Sigma = L L^T (Cholesky).

For N much longer than the noise's correlation time F tends to the Whittle form
sum_k Re(conj(J_k) J_k^T) / (N S_k) (J_k the DFT of the columns, S_k the noise spectrum at
bin k); the exact Toeplitz form holds for records of any length, and for white noise
(c_l = sigma^2 [l = 0]) it is :func:`cramer_rao_bound`'s. The estimator that attains it is
generalised least squares, the residual whitened by L^-1; the extraction's AR(p) whitening
(step 5 of its method) approximates L^-1 by a short filter.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import cholesky, solve_triangular, toeplitz

from . import _model

__all__ = ["CramerRao", "cramer_rao_bound", "damped_sinusoids", "fit_cramer_rao"]


@dataclass(frozen=True)
class CramerRao:
    """Lower bounds on the standard deviations of the line parameters.

    Attributes
    ----------
    sigma_Hz, fwhm_sigma_Hz : ndarray, shape (K,)
        Frequency and FWHM bounds (Hz).
    amplitude_sigma : ndarray, shape (K,)
        Amplitude bound (signal units).
    phase_sigma_rad : ndarray, shape (K,)
        Phase bound (rad).
    covariance : ndarray, shape (4K, 4K)
        Bound on the covariance of ``[f_Hz, fwhm_Hz, amplitude, phase_rad]`` per line.
    """

    sigma_Hz: np.ndarray
    fwhm_sigma_Hz: np.ndarray
    amplitude_sigma: np.ndarray
    phase_sigma_rad: np.ndarray
    covariance: np.ndarray


def damped_sinusoids(time_s, f_Hz, fwhm_Hz, amplitude, phase_rad, background="none",
                     background_parameters=None) -> np.ndarray:
    """The noiseless signal ``sum_j a_j exp(-pi fwhm_j (t - t0)) cos(2 pi f_j (t - t0) +
    phi_j)`` plus the background, t0 = ``time_s[0]``.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Times (s), evenly spaced.
    f_Hz, fwhm_Hz, amplitude, phase_rad : array_like, shape (K,)
        Frequency (Hz), full width at half maximum (Hz; decay rate pi * fwhm), amplitude
        at t0 and phase at t0 (rad) of each line.
    background : {"none", "constant", "exponential"}
    background_parameters : dict, optional
        ``offset``, and for ``"exponential"`` ``amplitude`` and ``rate_per_s`` (1/s).

    Returns
    -------
    ndarray, shape (N,)
    """
    time = np.asarray(time_s, dtype=float)
    dt = (time[-1] - time[0]) / (len(time) - 1)
    theta = _model.kernel_parameters(f_Hz, fwhm_Hz, amplitude, phase_rad, dt, background,
                                     background_parameters)
    return _model.model((time - time[0]) / dt, theta, len(np.atleast_1d(f_Hz)), background)


def cramer_rao_bound(time_s, f_Hz, fwhm_Hz, amplitude, phase_rad, noise_sigma,
                     background="none", background_parameters=None) -> CramerRao:
    """Cramer-Rao bound of the lines' parameters, all other parameters unknown too.

    Parameters
    ----------
    time_s, f_Hz, fwhm_Hz, amplitude, phase_rad, background, background_parameters
        As :func:`damped_sinusoids`: the true signal.
    noise_sigma : float
        Standard deviation of the white Gaussian noise per sample (signal units).

    Returns
    -------
    CramerRao

    Notes
    -----
    For one undamped line and no background this reproduces the classical bound
    ``var(omega) >= 24 sigma^2 / (a^2 N (N^2 - 1))`` (rad/sample)^2 away from 0 and the
    Nyquist frequency; the tests check it.
    """
    time = np.asarray(time_s, dtype=float)
    dt = (time[-1] - time[0]) / (len(time) - 1)
    k = len(np.atleast_1d(f_Hz))
    theta = _model.kernel_parameters(f_Hz, fwhm_Hz, amplitude, phase_rad, dt, background,
                                     background_parameters)
    _, jac = _model.model_jacobian((time - time[0]) / dt, theta, k, background)
    fisher = jac.T @ jac / noise_sigma ** 2
    covariance = np.linalg.inv(fisher)
    _, line_covariance = _model.physical_lines(theta, covariance, k, dt)
    sigma = np.sqrt(np.diag(line_covariance)).reshape(k, 4)
    return CramerRao(sigma[:, 0], sigma[:, 1], sigma[:, 2], sigma[:, 3], line_covariance)


def fit_cramer_rao(fit, time_s, noise_autocovariance) -> CramerRao:
    """Cramer-Rao bound of the lines of `fit`'s own signal model, at its parameters, in
    stationary Gaussian noise of the given autocovariance (module docstring).

    The model is the fit's: its lines with their envelopes (exponential, or Gaussian about
    the fit's pump), its background (``"exponential"``, ``"thermal"``, ...), every
    parameter unknown. Evaluated at a fit of the noiseless signal, it is the bound of that
    signal model for the signal as it is (the lab benchmark's use).

    Parameters
    ----------
    fit : LineFit
        A result of :func:`monofit.extraction.extract_lines`.
    time_s : array_like, shape (M,)
        The trace's sample times (s); the samples from the fit's t0 on are those bounded.
    noise_autocovariance : array_like, shape (L,)
        c_0, c_1, ... (signal units squared) of the noise, c_l = 0 beyond the array; at least
        one value, c_0 > 0. ``[sigma**2]`` is white noise.

    Returns
    -------
    CramerRao

    Raises
    ------
    ValueError
        The autocovariance is not that of a noise (c_0 <= 0, or Sigma not positive
        definite over the samples), or no sample lies from t0 on.
    """
    time = np.asarray(time_s, dtype=float)
    dt = fit.sampling_interval_s
    size = int(np.count_nonzero(time >= fit.time_origin_s - 1e-6 * dt))
    acov = np.asarray(noise_autocovariance, dtype=float).ravel()
    if size == 0:
        raise ValueError(f"`time_s` has no sample from the fit's t0 = {fit.time_origin_s!r} s on")
    if not (acov.size and np.all(np.isfinite(acov)) and acov[0] > 0):
        raise ValueError(f"`noise_autocovariance` must be finite with c_0 > 0, got "
                         f"{acov[:3]!r}")
    column = np.zeros(size)
    column[: min(size, acov.size)] = acov[:size]
    scale = fit._scale
    k = len(fit.lines)
    theta = fit._theta
    n = np.arange(size, dtype=float)
    _, jac = _model.model_jacobian(n, theta, k, _model.FIT_FORM[fit.background],
                                   gauss=fit._gauss, pump=fit._pump)
    try:
        lower = cholesky(toeplitz(column / scale**2), lower=True)
    except np.linalg.LinAlgError as error:
        raise ValueError(f"`noise_autocovariance` is not positive definite over {size} "
                         f"samples: {error}") from None
    whitened = solve_triangular(lower, jac, lower=True)
    covariance = _model.covariance_from_jacobian(whitened, 1.0)
    _, line_covariance = _model.physical_lines(theta, covariance, k, dt, scale=scale,
                                               gauss=fit._gauss)
    order = np.argsort(fit._theta[0: 4 * k: 4], kind="stable")
    index = (4 * order[:, None] + np.arange(4)).ravel()
    line_covariance = line_covariance[np.ix_(index, index)]
    sigma = np.sqrt(np.maximum(np.diag(line_covariance), 0.0)).reshape(k, 4)
    return CramerRao(sigma[:, 0], sigma[:, 1], sigma[:, 2], sigma[:, 3], line_covariance)
