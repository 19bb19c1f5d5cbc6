"""Which dispersion branches a measurement sees: the visibility rules of a scene.

A transient-grating (or any surface-displacement) probe sees a branch in proportion to the
vertical motion it carries. A rule turns the normalised mode amplitudes of
:class:`monofit.models.Dispersion` (u0, w0, Q, Z, R theta; unit sum of squares, vertical ones
reported as real numbers with the factor i taken out) into a *visibility weight* in [0, 1];
a branch is detected at a wavenumber when its weight is at least the scene's
``measurement.detection_threshold``.

Rules (``measurement.visibility``):

``"vertical"`` (default)
    weight = sqrt(w0^2 + Z^2): the vertical amplitude of the substrate surface and of the
    spheres together. Nearly horizontal and rotational modes (Q, R theta, u0) have weight
    near 0 and are missed, as in real data.
``"substrate"``
    weight = ``|w0|``: a probe that sees only the substrate surface between the spheres.
``"all"``
    weight = 1 for every real branch: an ideal probe that sees every mode.

Leaky branches (`monofit.models.solve(..., leaky=True)`) have complex amplitudes, still of
unit sum of ``|.|^2``: the weights then take the moduli, sqrt(``|w0|^2 + |Z|^2``) and ``|w0|``
(the probe sees the amplitude of the vertical motion, whatever its phase); for real
amplitudes these are the expressions above, bit for bit.

A leaky line is also broad. Its *line detectability* in the likelihood is the smooth step
g = 1 / (1 + (Q_min / Q)^4) of its quality factor Q = Re f / FWHM = Re f / (2 Im f):
1 for a bound line (Im f = 0, exactly), 1/2 at Q = :data:`MIN_QUALITY_FACTOR` = 3 (the
synthetic generator keeps the lines with Q >= 3, as it keeps those whose weight reaches the
detection threshold), 0.012 at Q = 1, the broadest line the leaky solve returns (half width
at most half the frequency, `monofit.models.leaky.DEFAULT_WIDTH`), so that a branch which
leaves that search region as the parameters move drops out of the sum almost without a
step.
"""
from __future__ import annotations

import numpy as np

from ..formats.scene import DEFAULT_VISIBILITY, VISIBILITY_RULES

__all__ = ["MIN_QUALITY_FACTOR", "line_detectability", "visibility_weight"]

#: Quality factor Re f / FWHM at which a line counts as half detected (module docstring).
MIN_QUALITY_FACTOR = 3.0

_W0, _Z = 1, 3  # columns of monofit.models.AMPLITUDES = (u0, w0, Q, Z, Rtheta)


def visibility_weight(modes: np.ndarray, rule: str = DEFAULT_VISIBILITY) -> np.ndarray:
    """Visibility weight of every root.

    Parameters
    ----------
    modes : ndarray, shape (n_k, n_max, 5), real or complex
        Normalised amplitudes (u0, w0, Q, Z, R theta) of :attr:`monofit.models.Dispersion.modes`,
        NaN where a row has no root; complex ones (leaky branches) enter by their moduli.
    rule : str
        One of :data:`VISIBILITY_RULES`.

    Returns
    -------
    ndarray, shape (n_k, n_max)
        Weight in [0, 1] of each root; NaN where `modes` is NaN (no root).
    """
    if rule not in VISIBILITY_RULES:
        raise ValueError(f"`rule` must be one of {VISIBILITY_RULES}, got {rule!r}")
    modes = np.asarray(modes)
    if np.iscomplexobj(modes):
        modes = np.abs(modes)
    modes = np.asarray(modes, dtype=float)
    if modes.ndim != 3 or modes.shape[-1] != 5:
        raise ValueError(f"`modes` must have shape (n_k, n_max, 5), got {modes.shape}")
    if rule == "vertical":
        weight = np.hypot(modes[..., _W0], modes[..., _Z])
    elif rule == "substrate":
        weight = np.abs(modes[..., _W0])
    else:
        weight = np.where(np.isnan(modes).any(axis=-1), np.nan, 1.0)
    # The amplitudes have unit norm; clip the last-bit excess of hypot.
    return np.minimum(weight, 1.0)


def line_detectability(f_Hz: np.ndarray, min_quality: float = MIN_QUALITY_FACTOR) -> np.ndarray:
    """Line detectability g = 1 / (1 + (Q_min / Q)^4) of lines at complex frequencies.

    Parameters
    ----------
    f_Hz : ndarray, complex or real
        Re f the line frequency, Im f >= 0 its half width at half maximum (Hz); NaN where no
        branch.
    min_quality : float
        Q_min, the quality factor Re f / FWHM at which g = 1/2.

    Returns
    -------
    ndarray, same shape, float
        g in [0, 1]: exactly 1 where Im f = 0 (and for real input), NaN where `f_Hz` is NaN.
    """
    f = np.asarray(f_Hz)
    if not np.iscomplexobj(f):
        return np.where(np.isnan(f), np.nan, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = 2.0 * min_quality * f.imag / f.real  # Q_min / Q
    return np.where(f.imag == 0, np.where(np.isnan(f.real), np.nan, 1.0),
                    1.0 / (1.0 + ratio ** 4))
