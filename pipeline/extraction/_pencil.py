"""Matrix pencil (Hua & Sarkar 1990) and the windowed, zero-padded spectrum used to detect lines.

Kernels in sample units (frequency in cycles per sample); inputs are trusted.
"""
from __future__ import annotations

import numpy as np

__all__ = ["PencilBasis", "detect_peaks", "detection_threshold", "pencil_basis", "pencil_poles",
           "spectrum"]

#: Largest pencil parameter L: the Hankel matrix is (N - L) x (L + 1); beyond this the SVD
#: costs more than it gains (the nonlinear refinement recovers the rest).
MAX_PENCIL = 400
#: Power ratio below which a peak next to a stronger one is taken for its side lobe.
LEAKAGE = 2e-3


class PencilBasis:
    """Right singular vectors of the Hankel matrix of a signal, computed once per signal."""

    def __init__(self, vh: np.ndarray, singular_values: np.ndarray):
        self.vh = vh
        self.singular_values = singular_values


def pencil_basis(y: np.ndarray, max_order: int) -> PencilBasis:
    """Leading `max_order` right singular vectors of the (N - L) x (L + 1) Hankel matrix of
    `y`, L = min(N // 3, MAX_PENCIL)."""
    n = len(y)
    pencil = int(min(max(n // 3, max_order + 1), MAX_PENCIL, n - max_order - 1))
    rows = n - pencil
    hankel = np.lib.stride_tricks.sliding_window_view(y, pencil + 1)[:rows]
    # Right singular vectors as eigenvectors of the (L + 1) x (L + 1) Gram matrix: the
    # signal subspace only needs the leading ones, at a fraction of the cost of the SVD.
    eigenvalues, vectors = np.linalg.eigh(hankel.T @ hankel)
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


def detect_peaks(frequency, power, window_energy, band, n, false_alarm):
    """Local maxima of `power` within `band` (cycles per sample) above the noise threshold.

    The noise power per bin is estimated as median(power in band) / ln 2 (white noise gives
    an exponential distribution of mean s2 * window_energy, whose median is ln 2 times the
    mean). A peak is detected when its power exceeds ln(n_independent / false_alarm) times
    that mean, n_independent = n * (band width) the independent bins in the band: the
    probability that noise alone gives a detection anywhere in the band is `false_alarm`.

    Returns
    -------
    peaks : ndarray of float
        Frequencies (cycles per sample) of the detected peaks, strongest first.
    noise_power : float
        Estimated mean noise power per bin.
    """
    inside = (frequency >= band[0]) & (frequency <= band[1])
    noise_power = float(np.median(power[inside]) / np.log(2.0))
    threshold = detection_threshold(noise_power, band, n, false_alarm)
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
