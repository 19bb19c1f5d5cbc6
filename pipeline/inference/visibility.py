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
"""
from __future__ import annotations

import numpy as np

from ..formats.scene import DEFAULT_VISIBILITY, VISIBILITY_RULES

__all__ = ["visibility_weight"]

_W0, _Z = 1, 3  # columns of monofit.models.AMPLITUDES = (u0, w0, Q, Z, Rtheta)


def visibility_weight(modes: np.ndarray, rule: str = DEFAULT_VISIBILITY) -> np.ndarray:
    """Visibility weight of every root.

    Parameters
    ----------
    modes : ndarray, shape (n_k, n_max, 5)
        Normalised amplitudes (u0, w0, Q, Z, R theta) of :attr:`monofit.models.Dispersion.modes`,
        NaN where a row has no root.
    rule : str
        One of :data:`VISIBILITY_RULES`.

    Returns
    -------
    ndarray, shape (n_k, n_max)
        Weight in [0, 1] of each root; NaN where `modes` is NaN (no root).
    """
    if rule not in VISIBILITY_RULES:
        raise ValueError(f"`rule` must be one of {VISIBILITY_RULES}, got {rule!r}")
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
