"""Covariance of least-squares parameters when the residual is not white noise.

The extraction's estimate is the least-squares optimum theta of the (whitened, when an
autoregressive noise model was fitted) samples: J^T r = 0 with J, shape (N, P), the Jacobian
and r, shape (N,), the residual at theta. To first order theta - theta_true =
(J^T J)^-1 J^T e for the noise (and misfit) e, so that

    Cov(theta) = (J^T J)^-1 J^T Sigma J (J^T J)^-1,        Sigma = Cov(e),

which is ``s^2 (J^T J)^-1`` only when Sigma = s^2 I (white noise, the model exact). Lab
traces have neither: scope noise is band-limited (lag-1 autocorrelation 0.89-0.99 on the
shipped tungsten records) and a background or envelope the model lacks leaves a residual
that is a smooth function of time. The methods (:data:`METHODS`):

``"white"``      ``s^2 (J^T J)^-1``, s^2 = RSS / (N - P): the Fisher information of white
                 Gaussian noise.
``"hac"``        The sandwich with the middle J^T Sigma J estimated from the scores
                 u_t = J_t r_t as sum over lags |l| <= L of (1 - |l| / (L + 1)) Gamma_l,
                 Gamma_l = sum_t u_t u_{t+l}^T (Newey & West 1987, Econometrica 55, 703:
                 the Bartlett weights keep it positive semi-definite), times N / (N - P).
                 L from Andrews' (1991, Econometrica 59, 817) AR(1) plug-in for the
                 Bartlett kernel, L = 1.1447 (alpha N)^(1/3), alpha = 4 rho^2 /
                 ((1 - rho)^2 (1 + rho)^2), rho the lag-1 autocorrelation of the residual,
                 at least 1 and at most N / 4.
``"whittle"``    The inverse of the Whittle (coloured Gaussian noise) Fisher matrix,
                 F = sum_k Re(conj(J_k) J_k^T) / S_k over the DFT bins k of the columns of
                 J, S_k the residual's periodogram smoothed over 2 h + 1 bins (Daniell,
                 h = ceil(N^(1/3))). It is the covariance of the efficient estimator of a
                 model exact in stationary Gaussian noise of spectrum S; for the least
                 squares it equals the sandwich where S is flat across the band that a
                 parameter's column occupies (a line's width), and is smaller otherwise
                 (Gauss-Markov).
``"bootstrap"``  The moving-block bootstrap (Kunsch 1989, Ann. Stat. 17, 1217) of the
                 residual, linearised: B = 200 replicates r* of blocks of length L (as for
                 ``"hac"``) drawn with replacement, each moving theta by
                 (J^T J)^-1 J^T r*; their sample covariance, times N / (N - P). To first
                 order it estimates the same sandwich with a Bartlett-like kernel; a
                 replicate costs one product instead of a refit (a refit costs a whole
                 least squares, 0.1-1 s on a 2000-sample trace).

All four use the columns scaled to unit norm and the pseudo-inverse of
:func:`monofit.extraction._model.covariance_from_jacobian` (directions the data do not
determine are left out).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import toeplitz

__all__ = ["BOOTSTRAP_REPLICATES", "DESCRIPTIONS", "METHODS", "bandwidth",
           "covariance_under", "parameter_covariance"]

#: Covariance methods (module docstring).
METHODS = ("white", "hac", "whittle", "bootstrap")
#: What each method's sigma is, for a peaks file's notes.
DESCRIPTIONS = {
    "white": "the Fisher information of white noise",
    "hac": "the sandwich of the residual's autocorrelation (Newey-West)",
    "whittle": "the Whittle Fisher information of the residual's spectrum",
    "bootstrap": "a linearised block bootstrap of the residual",
}
#: Replicates of the linearised block bootstrap.
BOOTSTRAP_REPLICATES = 200
_RCOND = 1e-9


def bandwidth(residual: np.ndarray) -> int:
    """Lag window L of the sandwich and block length of the bootstrap (module docstring):
    Andrews' AR(1) plug-in for the Bartlett kernel, clipped to [1, N / 4]."""
    r = residual - residual.mean()
    n = len(r)
    denominator = float(r @ r)
    rho = float(r[:-1] @ r[1:]) / denominator if denominator > 0 else 0.0
    rho = min(max(rho, -0.999), 0.999)
    alpha = 4.0 * rho**2 / ((1.0 - rho) ** 2 * (1.0 + rho) ** 2)
    lags = 1.1447 * (alpha * n) ** (1.0 / 3.0)
    return int(min(max(math.ceil(lags), 1), max(n // 4, 1)))


def _bread(jac: np.ndarray):
    """(J^T J)^+ of the unit-norm columns, the column norms, and the pseudo-inverse
    J^+ = (J^T J)^+ J^T of the scaled columns (shape (P, N))."""
    norms = np.linalg.norm(jac, axis=0)
    norms[norms == 0] = 1.0
    u, s, vt = np.linalg.svd(jac / norms, full_matrices=False)
    keep = s > _RCOND * s[0] if s.size else s.astype(bool)
    inverse = (vt[keep].T / s[keep] ** 2) @ vt[keep]
    pseudo = (vt[keep].T / s[keep]) @ u[:, keep].T
    return inverse, norms, pseudo


def parameter_covariance(jac: np.ndarray, residual: np.ndarray, dof: int, method: str,
                         rng: np.random.Generator | None = None) -> np.ndarray:
    """Covariance of the least-squares parameters by `method` (module docstring).

    Parameters
    ----------
    jac : ndarray, shape (N, P)
        Jacobian of the residual at the optimum (of the samples fitted: whitened ones when a
        noise model was used).
    residual : ndarray, shape (N,)
        The residual there.
    dof : int
        Degrees of freedom of the residual, N - P (less a noise model's order), >= 1.
    method : {"white", "hac", "whittle", "bootstrap"}
    rng : numpy.random.Generator, optional
        The bootstrap's draws (default: ``numpy.random.default_rng(0)``, so that a trace
        always gives the same sigmas).

    Returns
    -------
    ndarray, shape (P, P)
    """
    if method not in METHODS:
        raise ValueError(f"`uncertainty` must be one of {list(METHODS)}, got {method!r}")
    n, size = jac.shape
    if size == 0:
        return np.empty((0, 0))
    inverse, norms, pseudo = _bread(jac)
    scale = np.outer(norms, norms)
    rss = float(residual @ residual)
    if method == "white":
        return rss / dof * inverse / scale
    inflation = n / dof
    if method == "whittle":
        return _whittle(jac / norms, residual) / scale
    lags = bandwidth(residual)
    if method == "hac":
        scores = (jac / norms) * residual[:, None]
        middle = scores.T @ scores
        for lag in range(1, lags + 1):
            gamma = scores[:-lag].T @ scores[lag:]
            middle += (1.0 - lag / (lags + 1.0)) * (gamma + gamma.T)
        return inflation * (inverse @ middle @ inverse) / scale
    rng = np.random.default_rng(0) if rng is None else rng
    blocks = math.ceil(n / lags)
    starts = rng.integers(0, n - lags + 1, size=(BOOTSTRAP_REPLICATES, blocks))
    index = (starts[:, :, None] + np.arange(lags)).reshape(BOOTSTRAP_REPLICATES, -1)[:, :n]
    replicates = residual[index]
    shifts = replicates @ pseudo.T
    return inflation * np.cov(shifts, rowvar=False).reshape(size, size) / scale


def _whittle(jac: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Inverse of the Whittle Fisher matrix (module docstring) for unit-norm columns."""
    n = len(residual)
    periodogram = np.abs(np.fft.fft(residual)) ** 2 / n
    half = int(math.ceil(n ** (1.0 / 3.0)))
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    # Circular smoothing: the periodogram of a real signal is periodic in k.
    wrapped = np.concatenate((periodogram[-half:], periodogram, periodogram[:half]))
    density = np.convolve(wrapped, kernel, mode="valid")
    density = np.maximum(density, 1e-300 + 1e-12 * float(np.max(density)))
    transform = np.fft.fft(jac, axis=0)
    fisher = np.real((transform.conj() / density[:, None]).T @ transform) / n
    _, s, vt = np.linalg.svd(fisher, hermitian=True)
    keep = s > _RCOND**2 * s[0] if s.size else s.astype(bool)
    return (vt[keep].T / s[keep]) @ vt[keep]


def covariance_under(jac: np.ndarray, whiten: np.ndarray, acov: np.ndarray) -> np.ndarray:
    """Covariance (shape (P, P)) of the least squares of the samples through the FIR filter
    `whiten` = [w_0, ..., w_p] (out_i = sum_l w_l x_(i+p-l)) whose Jacobian there is `jac`
    (shape (N - p, P)), when the unfiltered noise has the autocovariance `acov` (c_0 ...
    c_(N-1)):

        Cov = (J_a^T J_a)^+ J_a^T W Sigma W^T J_a (J_a^T J_a)^+,   J_a = `jac`,

    Sigma the Toeplitz matrix of `acov` (columns scaled to unit norm for the pseudo-inverse,
    as :func:`monofit.extraction._uncertainty.parameter_covariance`)."""
    size = jac.shape[1]
    if size == 0:
        return np.empty((0, 0))
    order = len(whiten) - 1
    count = jac.shape[0] + order
    inverse, norms, _ = _bread(jac)
    unit = jac / norms
    adjoint = np.zeros((count, size))
    for lag, tap in enumerate(whiten):
        adjoint[order - lag: count - lag] += tap * unit
    middle = adjoint.T @ (toeplitz(acov[:count]) @ adjoint)
    return inverse @ middle @ inverse / np.outer(norms, norms)
