"""The character of a branch, read from its mode amplitudes: which motion dominates.

A mode's amplitudes (u0, w0, Q, Z, R theta) (:data:`monofit.models.AMPLITUDES`) have unit sum
of squares (of ``|.|^2`` for a leaky mode). Its shares of the four motions are

* substrate: ``|u0|^2 + |w0|^2``, the surface of the half-space;
* vertical sphere translation: ``|Z|^2``;
* horizontal sphere translation: ``|Q|^2``;
* sphere rotation: ``|R theta|^2``;

and the mode is named after the largest share, as the paper names the contact resonances
(the first letter of a subscript the dominant motion, Sec. "Contact resonances"):

* ``Rayleigh-like``: mostly substrate motion, the surface wave, which follows ``c_R k`` away
  from the resonances;
* ``N``: mostly vertical sphere motion, the normal resonance ``omega_N``;
* ``HR``: mostly horizontal, the lower horizontal-rotational resonance ``omega_HR``;
* ``RH``: mostly rotation, the upper one ``omega_RH``.

Along a branch the character changes at each avoided crossing (the lowest branch of
isolated spheres is Rayleigh-like at long wavelengths and N past the crossing with omega_N):
:func:`branch_name` names a branch by its character at both ends of the stretch where it
exists, ``"Rayleigh-like → N"``, or once where both ends agree.

Physics only: arrays in, names out.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CHARACTERS", "branch_name", "mode_character"]

#: The names, in the order of the shares (substrate, Z, Q, R theta).
CHARACTERS = ("Rayleigh-like", "N", "HR", "RH")


def _shares(modes: np.ndarray) -> np.ndarray:
    """Shares (substrate, Z, Q, R theta) of amplitudes ``(..., 5)``, shape ``(..., 4)``."""
    power = np.abs(np.asarray(modes)) ** 2
    return np.stack([power[..., 0] + power[..., 1], power[..., 3], power[..., 2],
                     power[..., 4]], axis=-1)


def mode_character(modes: np.ndarray) -> np.ndarray:
    """The character of each mode.

    Parameters
    ----------
    modes : ndarray, shape (..., 5)
        Amplitudes (u0, w0, Q, Z, R theta), real or complex, NaN-padded.

    Returns
    -------
    ndarray of str, shape (...)
        One of :data:`CHARACTERS` per mode, ``""`` where the amplitudes are not finite.
    """
    shares = _shares(modes)
    finite = np.all(np.isfinite(shares), axis=-1)
    index = np.argmax(np.where(np.isfinite(shares), shares, -1.0), axis=-1)
    names = np.asarray(CHARACTERS, dtype=object)[index]
    return np.where(finite, names, "").astype(str)


def branch_name(modes: np.ndarray) -> str:
    """A branch's name: its character at the smallest and at the largest k where it exists.

    Parameters
    ----------
    modes : ndarray, shape (n_k, 5)
        Amplitudes of one branch along k (ascending), NaN where the branch is missing.

    Returns
    -------
    str
        ``"first → last"``, or one name where both agree.

    Raises
    ------
    ValueError
        Where the branch has no finite mode at any k.
    """
    characters = mode_character(modes)
    present = characters[characters != ""]
    if present.size == 0:
        raise ValueError("the branch has no finite mode amplitudes: it has no character")
    first, last = str(present[0]), str(present[-1])
    return first if first == last else f"{first} \u2192 {last}"
