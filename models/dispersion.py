"""The public forward model: every branch of a monolayer, by model name."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .elastic import solve_elastic
from .names import LADDER, MODELS
from .rigid import solve_rigid
from .spheres import sphere_block
from .stitched import stitch
from .system import Monolayer

__all__ = ["MODELS", "Dispersion", "solve", "solve_batch", "branches", "AMPLITUDES"]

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
    modes : ndarray, shape (n_k, n_max, 5)
        Amplitudes (u0, w0, Q, Z, R theta), unit sum of squares, NaN-padded. For the wave
        exp(i (omega t - k x)) the physical vertical amplitudes are i w0 and i Z.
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


def _check_k(k) -> np.ndarray:
    k = np.atleast_1d(np.asarray(k, dtype=float))
    if k.ndim != 1:
        raise ValueError(f"`k` must be one-dimensional, got shape {k.shape}")
    bad = ~(np.isfinite(k) & (k > 0))
    if bad.any():
        raise ValueError(f"`k` must be positive and finite (rad/m), got {k[bad][0]!r}")
    return k


def solve(monolayer: Monolayer, k, model: str = "elastic-full", *, verify: bool = True,
          springs: dict | None = None, rtol: float | None = None) -> Dispersion:
    """Every real branch of `model` at wavenumbers `k`.

    Parameters
    ----------
    monolayer : Monolayer
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m), positive.
    model : str
        One of `MODELS`. Elastic models return all branches with 0 < omega < c_T k;
        rigid-base models all branches with omega > 0.
    verify : bool
        Elastic models: re-count the modes between the roots (Wittrick-Williams) and raise
        `DispersionError` on any disagreement.
    springs : dict, optional
        Per-wavenumber contact springs ("K_N", "K_S", "G_N", "G_S", arrays shaped like `k`,
        N/m) replacing the monolayer's: many parameter sets solved in one vectorised call
        (see `solve_batch`). The stitched model keeps the formulation and crossover of
        `monolayer` itself.
    rtol : float, optional
        Elastic models: relative tolerance of the root refinement on (omega / c_T k)^2
        (default 4 ulps, full precision; looser values trade accuracy for speed).

    Raises
    ------
    ValueError
        For a bad argument (`model`, `k`).
    DispersionError
        Where the method cannot answer: a wavenumber whose scales leave the floating-point
        range, a rigid-base branch below the eigensolver's resolution, a failed mode count.
    """
    if model not in MODELS:
        raise ValueError(f"`model` must be one of {MODELS}, got {model!r}")
    k = _check_k(k)
    if model == "stitched":
        options = {"verify": verify} if rtol is None else {"verify": verify, "rtol": rtol}
        omega, amp, info = stitch(monolayer, k, springs, **options)
        return Dispersion(k=k, omega=omega, modes=amp, model=model, info=info)
    substrate, lattice = LADDER[model]
    block = sphere_block(monolayer, k, lattice, springs)
    if substrate == "rigid":
        omega, amp = solve_rigid(block, k)
        amp = np.concatenate([np.zeros(amp.shape[:2] + (2,)), amp], axis=2)
        amp[np.isnan(omega)] = np.nan
    else:
        options = {} if rtol is None else {"rtol": float(rtol)}
        omega, amp = solve_elastic(monolayer, k, block, verify=verify, **options)
        if block.dofs == ("Z",):
            full = np.zeros(amp.shape[:2] + (5,))
            full[..., [0, 1, 3]] = amp
            full[np.isnan(omega)] = np.nan
            amp = full
    return Dispersion(k=k, omega=omega, modes=amp, model=model)


def solve_batch(monolayer: Monolayer, k, model: str, springs: dict, *, verify: bool = True,
                return_modes: bool = False):
    """Branches for many parameter sets at the same wavenumbers, in one vectorised solve.

    Parameters
    ----------
    monolayer : Monolayer
        Materials, geometry and the springs not given in `springs`.
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m).
    model : str
    springs : dict
        Any of "K_N", "K_S", "G_N", "G_S": arrays of shape (n_sets,) (N/m).

    return_modes : bool
        Also return the mode amplitudes.

    Returns
    -------
    omega : ndarray, shape (n_sets, n_k, n_max)
        Angular frequencies (rad/s), ascending, NaN-padded.
    modes : ndarray, shape (n_sets, n_k, n_max, 5)
        Only with `return_modes`: amplitudes (u0, w0, Q, Z, R theta) as in `Dispersion`.
    """
    k = _check_k(k)
    arrays = {name: np.atleast_1d(np.asarray(v, float)) for name, v in springs.items()}
    n_sets = max((v.size for v in arrays.values()), default=1)
    for name, v in arrays.items():
        if v.ndim != 1 or v.size not in (1, n_sets):
            raise ValueError(f"`springs[{name!r}]` must have shape ({n_sets},), got {v.shape}")
        if not np.all(np.isfinite(v) & (v >= 0)):
            raise ValueError(f"`springs[{name!r}]` must be non-negative and finite, got {v}")
    rows = {name: np.repeat(np.broadcast_to(v, (n_sets,)), k.size) for name, v in arrays.items()}
    d = solve(monolayer, np.tile(k, n_sets), model, verify=verify, springs=rows)
    omega = d.omega.reshape(n_sets, k.size, -1)
    if return_modes:
        return omega, d.modes.reshape(n_sets, k.size, -1, 5)
    return omega


def branches(monolayer: Monolayer, k, model: str = "elastic-full") -> np.ndarray:
    """Frequencies (Hz) of every real branch, shape (len(k), n_max), ascending, NaN-padded."""
    return solve(monolayer, k, model).f_Hz
