"""Matrix pencil (Hua & Sarkar 1990) and the windowed, zero-padded spectrum used to detect lines.

Kernels in sample units (frequency in cycles per sample); inputs are trusted.
"""
from __future__ import annotations

import numpy as np

__all__ = ["PencilBasis", "detect_peaks", "detection_threshold", "hankel_gram", "local_excess",
           "pencil_basis", "pencil_poles", "spectrum"]

#: Largest pencil parameter L: the Hankel matrix is (N - L) x (L + 1); beyond this the SVD
#: costs more than it gains (the nonlinear refinement recovers the rest).
MAX_PENCIL = 400
#: Power ratio below which a peak next to a stronger one is taken for its side lobe.
LEAKAGE = 2e-3
#: Width of the blocks of the local noise level (independent bins), and the excess over the
#: band's level from which detection follows it (:func:`local_excess`).
LOCAL_BLOCK = 16
LOCAL_EXCESS = 3.0


class PencilBasis:
    """Right singular vectors of the Hankel matrix of a signal, computed once per signal."""

    def __init__(self, vh: np.ndarray, singular_values: np.ndarray):
        self.vh = vh
        self.singular_values = singular_values


def hankel_gram(y: np.ndarray, pencil: int) -> np.ndarray:
    """The (L + 1) x (L + 1) Gram matrix ``H^T H`` of the (N - L) x (L + 1) Hankel matrix
    ``H[i, j] = y[i + j]`` of `y`, L = `pencil`, in O(N L) time and O(N + L^2) memory.

    ``G[j, j + d] = sum_{i < N - L} y[i + j] y[i + j + d]`` is constant along a diagonal but
    for the ends of the window: moving one step down diagonal d drops the product
    ``y[j] y[j + d]`` at the head and adds ``y[N - L + j] y[N - L + j + d]`` at the tail, so
    ``G[j, j + d] = c_d - sum_{m < j} y[m] y[m + d] + sum_{m < j} y[N - L + m] y[N - L + m + d]``,
    ``c_d = G[0, d]`` one dot product of length N - L per lag. The dense product of the
    strided Hankel view costs a copy of N x (L + 1) doubles (6.5 GB for 10^6 samples); this
    costs the same flops as the first row only, and its rounding error (each partial sum of
    L products of size ``y^2``) stays below ``L eps max(y^2)``, far below ``eps G[0, 0]``.
    """
    n = len(y)
    rows = n - pencil
    size = pencil + 1
    gram = np.empty((size, size))
    head, tail = y[:pencil], y[rows:]
    index = np.arange(size)
    for lag in range(size):
        first = float(np.dot(y[:rows], y[lag: lag + rows]))
        change = tail[: pencil - lag] * tail[lag:] - head[: pencil - lag] * head[lag:]
        diagonal = first + np.concatenate(([0.0], np.cumsum(change)))
        gram[index[: size - lag], index[lag:]] = diagonal
        gram[index[lag:], index[: size - lag]] = diagonal
    return gram


def pencil_basis(y: np.ndarray, max_order: int) -> PencilBasis:
    """Leading `max_order` right singular vectors of the (N - L) x (L + 1) Hankel matrix of
    `y`, L = min(N // 3, MAX_PENCIL), as eigenvectors of its Gram matrix
    (:func:`hankel_gram`, memory O(N + L^2)): the signal subspace only needs the leading
    ones, at a fraction of the cost of the SVD."""
    n = len(y)
    pencil = int(min(max(n // 3, max_order + 1), MAX_PENCIL, n - max_order - 1))
    eigenvalues, vectors = np.linalg.eigh(hankel_gram(y, pencil))
    order = np.argsort(eigenvalues)[::-1]
    singular = np.sqrt(np.maximum(eigenvalues[order], 0.0))
    return PencilBasis(vectors[:, order[:max_order]].T, singular)


def pencil_poles(basis: PencilBasis, order: int) -> np.ndarray:
    """The `order` signal poles z (complex, shape (order,)) of the rank-`order` pencil:
    eigenvalues of pinv(V1) V2, V1 and V2 the signal subspace without its last and first
    row. A pole z = exp(-g + 2 pi i f) is a line of frequency f and decay rate g."""
    if order == 0:
        return np.empty(0, dtype=complex)
    v = basis.vh[:order].conj().T  # (L + 1, order)
    v1, v2 = v[:-1], v[1:]
    return np.linalg.eigvals(np.linalg.lstsq(v1, v2, rcond=None)[0])


def spectrum(y: np.ndarray, pad_factor: int):
    """Hann-windowed, zero-padded power spectrum of `y`.

    Returns
    -------
    frequency : ndarray, shape (M,)
        Cycles per sample, 0 to 1/2.
    power : ndarray, shape (M,)
        ``|FFT|^2`` of the windowed, padded signal.
    window_energy : float
        Sum of the squared window: white noise of variance s2 gives mean power s2 * this.
    """
    n = len(y)
    window = np.hanning(n + 2)[1:-1]
    size = 1 << int(np.ceil(np.log2(max(pad_factor, 1) * n)))
    power = np.abs(np.fft.rfft(window * y, size)) ** 2
    return np.fft.rfftfreq(size), power, float(np.sum(window ** 2))


def detection_threshold(noise_power, band, n, false_alarm) -> float:
    """The power above which :func:`detect_peaks` takes a peak for a line: noise_power
    ln(n_independent / false_alarm), n_independent = max(n (band width), 1)."""
    independent = max(n * (band[1] - band[0]), 1.0)
    return float(noise_power * np.log(independent / false_alarm))


def local_excess(frequency, power, inside, n, noise_power) -> np.ndarray:
    """Factor (>= 1, shape of `power`) by which the local noise level exceeds the band's.

    The band is cut into blocks of LOCAL_BLOCK / n cycles per sample (LOCAL_BLOCK
    independent bins); a block's level is its lower quartile / ln(4/3) (for exponentially
    distributed white-noise powers the mean; a line filling up to three quarters of the
    block leaves it unchanged), interpolated between block centres. Where that level is
    more than LOCAL_EXCESS times the band's (the slope of a red spectrum: AR(1) noise of
    lag-1 correlation 0.9 is 5 to 19 times its mean below 0.05 cycles per sample) the
    factor is their ratio, else 1. The quartile of a block of pure white noise exceeds 3
    times its expectation with probability about 1e-3 (binomial: at most 3 of 16
    exponentials below 0.86 times their mean). The Lorentzian wings of a strong line are
    such a level too (there the cross term of line and noise makes peaks far above the
    noise power): the threshold is raised in the blocks around it (in about half of white
    traces with lines at SNR 50), so that a line much weaker than a neighbour within 16 / n
    may go undetected (it can still be fitted: K goes up to twice the detected peaks).
    """
    factor = np.ones_like(power)
    index = np.flatnonzero(inside)
    per_block = int(round(LOCAL_BLOCK * (len(frequency) - 1) * 2 / n))
    blocks = len(index) // max(per_block, 1)
    if blocks < 2 or noise_power <= 0:
        return factor
    used = index[: blocks * per_block].reshape(blocks, per_block)
    level = np.quantile(power[used], 0.25, axis=1) / np.log(4.0 / 3.0)
    centres = frequency[used].mean(axis=1)
    ratio = np.interp(frequency[index], centres, level) / noise_power
    factor[index] = np.where(ratio > LOCAL_EXCESS, ratio, 1.0)
    return factor


def detect_peaks(frequency, power, window_energy, band, n, false_alarm):
    """Local maxima of `power` within `band` (cycles per sample) above the noise threshold.

    The noise power per bin is estimated as median(power in band) / ln 2 (white noise gives
    an exponential distribution of mean s2 * window_energy, whose median is ln 2 times the
    mean). A peak is detected when its power exceeds ln(n_independent / false_alarm) times
    that mean, n_independent = n * (band width) the independent bins in the band: the
    probability that noise alone gives a detection anywhere in the band is `false_alarm`.
    Where the noise is not white the threshold follows its local level
    (:func:`local_excess`).

    Returns
    -------
    peaks : ndarray of float
        Frequencies (cycles per sample) of the detected peaks, strongest first.
    noise_power : float
        Estimated mean noise power per bin.
    """
    inside = (frequency >= band[0]) & (frequency <= band[1])
    noise_power = float(np.median(power[inside]) / np.log(2.0))
    threshold = detection_threshold(noise_power, band, n, false_alarm) * local_excess(
        frequency, power, inside, n, noise_power)
    local = np.zeros_like(inside)
    local[1:-1] = (power[1:-1] > power[:-2]) & (power[1:-1] >= power[2:])
    hits = np.flatnonzero(local & inside & (power > threshold))
    hits = hits[np.argsort(power[hits])[::-1]]
    # Side lobes of the Hann window (the first at 2.5 / n, -31.5 dB) are not lines: drop a
    # peak within 6 / n of a stronger one and below LEAKAGE times its power.
    kept = []
    for hit in hits:
        if not any(abs(frequency[hit] - frequency[other]) < 6.0 / n
                   and power[hit] < LEAKAGE * power[other] for other in kept):
            kept.append(hit)
    return frequency[np.array(kept, dtype=int)], noise_power
