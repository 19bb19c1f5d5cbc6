"""One rung of the model ladder at a time (:data:`monofit.models.names.LADDER`): the spheres on a
rigid base or on the elastic half-space, with the lattice treated vertically, in the long-wave
limit, as an effective medium or as the discrete lattice; and the branches' container."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .elastic import solve_elastic
from .names import LADDER
from .rigid import solve_rigid
from .spheres import sphere_block
from .system import Monolayer

__all__ = ["AMPLITUDES", "Dispersion", "check_wavenumbers", "solve_rung"]

#: Columns of `Dispersion.modes`. Vertical amplitudes are i times the reported value.
AMPLITUDES = ("u0", "w0", "Q", "Z", "Rtheta")


@dataclass(frozen=True)
class Dispersion:
    """Branches of one model at a set of wavenumbers.

    Attributes
    ----------
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    omega : ndarray, shape (n_k, n_max)
        Angular frequencies (rad/s) of every real branch, ascending per row, NaN-padded.
        From ``solve(..., leaky=True)``: complex, ascending in real part, Im omega >= 0 the
        amplitude decay rate (1/s).
    modes : ndarray, shape (n_k, n_max, 5)
        Amplitudes (u0, w0, Q, Z, R theta), unit sum of squares, NaN-padded. For the wave
        exp(i (omega t - k x)) the physical vertical amplitudes are i w0 and i Z. Complex
        with `leaky` (unit sum of ``|.|^2``, largest component real and positive).
    model : str
    info : dict
        What the model reports beside the branches (``stitched``: ``formulation``, "stitch"
        or "elastic-discrete"; for a stitch the crossover wavenumber
        ``crossover_k_rad_per_m`` and the largest relative mismatch of the two descriptions
        there, ``crossover_mismatch``; for "elastic-discrete" the ``reason`` no stitch
        exists, see `models.stitched`).
    """

    k: np.ndarray
    omega: np.ndarray
    modes: np.ndarray
    model: str
    info: dict = field(default_factory=dict)

    @property
    def f_Hz(self) -> np.ndarray:
        """Frequencies (Hz), shape (n_k, n_max)."""
        return self.omega / (2.0 * math.pi)


def check_wavenumbers(k) -> np.ndarray:
    """`k` as a 1-d float array of positive, finite wavenumbers (rad/m), else ValueError."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    if k.ndim != 1:
        raise ValueError(f"`k` must be one-dimensional, got shape {k.shape}")
    bad = ~(np.isfinite(k) & (k > 0))
    if bad.any():
        raise ValueError(f"`k` must be positive and finite (rad/m), got {k[bad][0]!r}")
    return k


def solve_rung(monolayer: Monolayer, k: np.ndarray, model: str, *, verify: bool = True,
               springs: dict | None = None, rtol: float | None = None,
               warm_start=None, mode_shapes: bool = True) -> Dispersion:
    """Every real branch of one rung of the ladder (a model of `LADDER`; arguments as for
    :func:`monofit.models.solve`, `k` and `warm_start` already checked; the rigid-base rungs,
    an eigenvalue problem, have no use for a warm start). Without `mode_shapes` an elastic
    rung skips the mode shapes: `modes` is then None (for `solve_batch` without
    ``return_modes``)."""
    substrate, lattice = LADDER[model]
    block = sphere_block(monolayer, k, lattice, springs)
    if substrate == "rigid":
        omega, amp = solve_rigid(block, k)
        amp = np.concatenate([np.zeros(amp.shape[:2] + (2,)), amp], axis=2)
        amp[np.isnan(omega)] = np.nan
    else:
        options = {} if rtol is None else {"rtol": float(rtol)}
        omega, amp = solve_elastic(monolayer, k, block, verify=verify, warm_start=warm_start,
                                   mode_shapes=mode_shapes, **options)
        if amp is not None and block.dofs == ("Z",):
            full = np.zeros(amp.shape[:2] + (5,))
            full[..., [0, 1, 3]] = amp
            full[np.isnan(omega)] = np.nan
            amp = full
    return Dispersion(k=k, omega=omega, modes=amp, model=model)
