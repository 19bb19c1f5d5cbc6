"""Monolayer on a rigid base: the discrete lattice (Eq. DRdet_disc) and its effective
medium (Eq. DRdet_cont_RB).

With the substrate held still, the spheres' equations of motion are the real symmetric
generalised eigenproblem K_p(k) v = omega^2 M v (`models.spheres`), solved exactly by a
symmetric eigensolver: three branches at every k, mode shapes from the eigenvectors.
"""
from __future__ import annotations

import numpy as np

from .errors import DispersionError
from .spheres import SphereBlock, check_zero_modes

__all__ = ["solve_rigid"]

#: Eigenvalues omega^2 at or below this fraction of the largest are the zero-frequency
#: rolling mode (or the effective medium's unstable one) and are not branches.
_ZERO_MODE = 1e-13


def solve_rigid(block: SphereBlock, k: np.ndarray | None = None):
    """Branches of the spheres on a rigid base.

    Parameters
    ----------
    block : SphereBlock
    k : ndarray, shape (n_k,), optional
        The wavenumbers (rad/m) of `block`, for error messages.

    Returns
    -------
    omega : ndarray, shape (n_k, n_p)
        Angular frequencies (rad/s), ascending, NaN where omega^2 <= 0.
    modes : ndarray, shape (n_k, n_p, n_p)
        Amplitudes in block.dofs (unit sum of squares; largest component positive).

    Raises
    ------
    DispersionError
        Where an eigenvalue is too small to resolve and is not a zero-frequency mode
        (`models.spheres.check_zero_modes`).
    """
    inv_sqrt_m = 1.0 / np.sqrt(block.mass)
    with np.errstate(over="ignore", invalid="ignore"):
        K = inv_sqrt_m[:, None] * block.stiffness * inv_sqrt_m[None, :]
    finite = np.all(np.isfinite(K), axis=(1, 2))
    if not finite.all():
        i = np.flatnonzero(~finite)[0]
        where = "" if k is None else f" at k = {k[i]:.6g} rad/m"
        raise DispersionError(f"rigid-base solver{where}: stiffness / mass overflows the "
                              "floating-point range: the method cannot answer there")
    lam, W = np.linalg.eigh(K)
    vecs = inv_sqrt_m[None, :, None] * W                     # columns are modes
    modes = np.swapaxes(vecs, 1, 2)
    modes = modes / np.linalg.norm(modes, axis=2, keepdims=True)
    big = np.argmax(np.abs(modes), axis=2)
    sign = np.sign(np.take_along_axis(modes, big[..., None], axis=2))
    modes = modes * sign
    scale = np.max(np.abs(lam), axis=1, keepdims=True)
    real = lam > _ZERO_MODE * scale
    check_zero_modes(block, lam, np.abs(lam) <= _ZERO_MODE * scale, _ZERO_MODE * scale[:, 0],
                     np.full(lam.shape[0], np.nan) if k is None else k, "rigid-base solver")
    omega = np.where(real, np.sqrt(np.where(real, lam, 0.0)), np.nan)
    # Keep real branches first (ascending), NaN padding after.
    order = np.argsort(np.where(real, lam, np.inf), axis=1, kind="stable")
    omega = np.take_along_axis(omega, order, axis=1)
    modes = np.take_along_axis(modes, order[..., None], axis=1)
    modes[np.isnan(omega)] = np.nan
    return omega, modes
