"""The public forward model: every branch of a monolayer, by model name (the rungs of the
ladder, :mod:`monofit.models.rungs`; the stitched model; the leaky branches)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .leaky import (
    DEFAULT_WIDTH,
    RowSubstrates,
    followed_poles,
    leaky_branches,
    leaky_stitched,
    monolayer_loss,
)
from .names import LADDER, MODELS
from .rungs import AMPLITUDES, Dispersion, check_wavenumbers, solve_rung
from .spheres import sphere_block
from .stitched import stitch
from .system import Monolayer

__all__ = ["MODELS", "Dispersion", "solve", "solve_batch", "solve_batch_substrates",
           "follow_batch", "branches", "AMPLITUDES"]

def solve(monolayer: Monolayer, k, model: str = "elastic-full", *, verify: bool = True,
          springs: dict | None = None, rtol: float | None = None, leaky: bool = False,
          max_frequency_Hz=None, max_width: float = DEFAULT_WIDTH,
          warm_start=None) -> Dispersion:
    """Every real branch of `model` at wavenumbers `k` (with `leaky`: and every leaky one).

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
    leaky : bool
        Elastic models and the elastic part of ``stitched``: also the poles above c_T k
        (`models.leaky`). `omega` and `modes` are then complex: Re omega the line's angular
        frequency, Im omega >= 0 its amplitude decay rate (the half width at half maximum,
        rad/s); bound branches have Im omega = 0 (unless the contacts are lossy,
        `Monolayer.loss_factor`). Every pole with c_T k <= Re omega <= 2 pi max_frequency_Hz
        and Im omega <= max_width Re omega is returned, counted by the argument principle.
    max_frequency_Hz : float or array_like, shape (n_k,), optional
        Top of the leaky search (Hz); default twice the larger of c_L k and the highest
        rigid-base sphere resonance (`models.leaky.default_max_frequency`).
    max_width : float
        Largest half width over frequency of a leaky line searched, in (0, 1].
    warm_start : array_like, shape (n_k, m), optional
        Angular frequencies (rad/s) of the real branches of a nearby problem at the same
        wavenumbers (the `omega` of an earlier call, NaN-padded; for example the previous
        parameter set of a fit): elastic rungs refine each root from the guess next to it,
        a few evaluations of the secular function instead of a whole bracket's. The roots
        are the same to the refinement's tolerance `rtol` (`models.elastic.solve_elastic`),
        whatever the guesses; which branches exist is decided as without it. The stitched
        model passes it to its elastic solve; the rigid-base rungs and the leaky solve
        ignore it.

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
    k = check_wavenumbers(k)
    warm_start = _check_warm_start(warm_start, k.size)
    if leaky:
        return _solve_leaky(monolayer, k, model, verify, springs, rtol, max_frequency_Hz,
                            max_width)
    if model == "stitched":
        options = {"verify": verify} if rtol is None else {"verify": verify, "rtol": rtol}
        if warm_start is not None:      # for its elastic solve (any guess is only a guess)
            options["warm_start"] = warm_start
        omega, amp, info = stitch(monolayer, k, springs, **options)
        return Dispersion(k=k, omega=omega, modes=amp, model=model, info=info)
    return solve_rung(monolayer, k, model, verify=verify, springs=springs, rtol=rtol,
                      warm_start=warm_start)


def _check_warm_start(warm_start, n_k: int):
    """`warm_start` as a float array of shape (n_k, m), or None; else ValueError."""
    if warm_start is None:
        return None
    guess = np.asarray(warm_start)
    if np.iscomplexobj(guess):
        guess = np.where(guess.imag == 0, guess.real, np.nan)   # leaky poles: no guess
    guess = np.asarray(guess, dtype=float)
    if guess.ndim != 2 or guess.shape[0] != n_k:
        raise ValueError(f"`warm_start` must have shape ({n_k}, m), one row per wavenumber, "
                         f"got {guess.shape}")
    return guess


def _solve_leaky(monolayer, k, model, verify, springs, rtol, max_frequency_Hz, max_width):
    if not (0 < max_width <= 1):
        raise ValueError(f"`max_width` must lie in (0, 1], got {max_width!r}")
    max_frequency = None
    if max_frequency_Hz is not None:
        f = np.asarray(max_frequency_Hz, dtype=float)
        if f.ndim > 1 or f.size not in (1, k.size) or not np.all(np.isfinite(f) & (f > 0)):
            raise ValueError("`max_frequency_Hz` must be positive and finite, a scalar or one "
                             f"per wavenumber, got {max_frequency_Hz!r}")
        max_frequency = 2.0 * math.pi * f
    if monolayer.has_spread:
        raise ValueError(
            "`leaky=True` solves the poles of one sphere's response; this monolayer has "
            f"stiffness_spread = {monolayer.stiffness_spread!r}, diameter_spread = "
            f"{monolayer.diameter_spread!r}: its averaged lines are in `models.response`")
    options = {} if rtol is None else {"rtol": rtol}
    if model == "stitched":
        omega, amp, info = leaky_stitched(monolayer, k, springs, max_frequency=max_frequency,
                                          width=max_width, verify=verify, **options)
        return Dispersion(k=k, omega=omega, modes=amp, model=model, info=info)
    substrate, lattice = LADDER[model]
    if substrate != "elastic":
        raise ValueError(f"`leaky=True` needs an elastic substrate; {model!r} has a rigid one")
    block = sphere_block(monolayer, k, lattice, springs)
    omega, amp = leaky_branches(monolayer, k, block, max_frequency=max_frequency,
                                width=max_width, verify=verify, **options)
    return Dispersion(k=k, omega=omega, modes=amp, model=model)


def solve_batch(monolayer: Monolayer, k, model: str, springs: dict, *, verify: bool = True,
                return_modes: bool = False, leaky: bool = False, warm_start=None):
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
        Also return the mode amplitudes (without, a rung of the ladder solved bound skips
        computing them).
    leaky : bool or array_like of bool, shape (n_k,)
        Also the leaky branches (`solve` with ``leaky=True``, default search region): `omega`
        and `modes` are then complex. A mask solves leaky only at the wavenumbers it marks
        (the costlier solve where it is needed) and bound at the others (imaginary part 0),
        in one complex array; an all-False mask is ``leaky=False`` (real arrays).
    warm_start : array_like, shape (n_sets, n_k, m) or (n_k, m), optional
        Branches (rad/s) of nearby parameter sets, per set or one for all (the `omega` of an
        earlier call): the bound roots of the elastic rungs are refined from them (`solve`).
        Where a leaky mask is given, only the bound solve at every wavenumber uses them.

    Returns
    -------
    omega : ndarray, shape (n_sets, n_k, n_max)
        Angular frequencies (rad/s), ascending (in real part), NaN-padded.
    modes : ndarray, shape (n_sets, n_k, n_max, 5)
        Only with `return_modes`: amplitudes (u0, w0, Q, Z, R theta) as in `Dispersion`.
    """
    k = check_wavenumbers(k)
    arrays = {name: np.atleast_1d(np.asarray(v, float)) for name, v in springs.items()}
    n_sets = max((v.size for v in arrays.values()), default=1)
    for name, v in arrays.items():
        if v.ndim != 1 or v.size not in (1, n_sets):
            raise ValueError(f"`springs[{name!r}]` must have shape ({n_sets},), got {v.shape}")
        if not np.all(np.isfinite(v) & (v >= 0)):
            raise ValueError(f"`springs[{name!r}]` must be non-negative and finite, got {v}")
    guess = _batch_warm_start(warm_start, n_sets, k.size)
    mask = np.asarray(leaky)
    if mask.ndim == 0:
        mask = np.full(k.size, bool(leaky))
    elif mask.shape != k.shape or mask.dtype != bool:
        raise ValueError(f"`leaky` must be a bool or a boolean mask of shape {k.shape}, got "
                         f"{leaky!r}")
    if mask.any() and not mask.all() and _bound_once(monolayer, model):
        return _solve_batch_bound_once(monolayer, k, model, springs, arrays, n_sets, mask,
                                       verify, return_modes, guess)
    if mask.any() and not mask.all():
        parts = [(m, solve_batch(monolayer, k[m], model, springs, verify=verify,
                                 return_modes=True, leaky=flag))
                 for m, flag in ((mask, True), (~mask, False))]
        n_max = max(part[1][0].shape[-1] for part in parts)
        omega = np.full((n_sets, k.size, n_max), np.nan + 0j)
        modes = np.full((n_sets, k.size, n_max, 5), np.nan + 0j)
        for m, (om, md) in parts:
            omega[:, m, :om.shape[-1]] = om
            modes[:, m, :om.shape[-1]] = md
        return (omega, modes) if return_modes else omega
    rows = {name: np.repeat(np.broadcast_to(v, (n_sets,)), k.size) for name, v in arrays.items()}
    flat_guess = None if guess is None else guess.reshape(n_sets * k.size, -1)
    if not return_modes and not mask.any() and model in LADDER and k.size:
        # A rung without the mode shapes, which nobody asked for.
        d = solve_rung(monolayer, np.tile(k, n_sets), model, verify=verify, springs=rows,
                       warm_start=flat_guess, mode_shapes=False)
        return d.omega.reshape(n_sets, k.size, -1)
    d = solve(monolayer, np.tile(k, n_sets), model, verify=verify, springs=rows,
              leaky=bool(mask.all()) and k.size > 0, warm_start=flat_guess)
    omega = d.omega.reshape(n_sets, k.size, -1)
    if return_modes:
        return omega, d.modes.reshape(n_sets, k.size, -1, 5)
    return omega


def solve_batch_substrates(monolayers, k, model: str, springs: dict, *, verify: bool = True,
                           return_modes: bool = False, leaky=False):
    """`solve_batch` for parameter sets that each have their own substrate: set i on
    ``monolayers[i]``, which differ from one another in the substrate's material only.

    Where every branch is a pole of the leaky solve (an elastic rung, lossy contacts, no
    spread, `leaky` at every wavenumber, bare half-spaces) the sets are solved in one
    vectorised leaky solve, each row on its own half-space (`models.leaky.RowSubstrates`):
    the substrate enters only through c_T k, mu k A and (c_T / c_L)^2, so every row's
    contour, count and poles are those of its set solved alone, to the last bit. Otherwise
    one `solve_batch` per set.

    Parameters
    ----------
    monolayers : sequence of Monolayer, length n_sets
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m).
    model : str
    springs : dict
        As for `solve_batch`: arrays of shape (n_sets,) (N/m).
    verify, return_modes, leaky
        As for `solve_batch`.

    Returns
    -------
    As `solve_batch`: omega, shape (n_sets, n_k, n_max) (and modes, shape
    (n_sets, n_k, n_max, 5)), NaN-padded.

    Raises
    ------
    ValueError
        No monolayer, or monolayers that differ in more than the substrate's material.
    DispersionError
        As `solve_batch`, for any set.
    """
    monolayers = list(monolayers)
    if not monolayers:
        raise ValueError("`monolayers` must hold at least one monolayer")
    first = monolayers[0]
    if any(replace(m, substrate=first.substrate) != first for m in monolayers[1:]):
        raise ValueError("`monolayers` must differ in the substrate's material only")
    k = check_wavenumbers(k)
    n_sets = len(monolayers)
    arrays = {name: np.broadcast_to(np.atleast_1d(np.asarray(v, float)), (n_sets,))
              for name, v in springs.items()}
    mask = np.asarray(leaky)
    everywhere = bool(mask.all()) if mask.ndim else bool(leaky)
    if everywhere and k.size and _poles_only(first, model):
        for name, v in arrays.items():
            if not np.all(np.isfinite(v) & (v >= 0)):
                raise ValueError(f"`springs[{name!r}]` must be non-negative and finite, got {v}")
        rows = {name: np.repeat(v, k.size) for name, v in arrays.items()}
        k_rows = np.tile(k, n_sets)
        block = sphere_block(first, k_rows, LADDER[model][1], rows)
        omega, modes = leaky_branches(first, k_rows, block, verify=verify,
                                      substrates=RowSubstrates.of(
                                          [m.substrate for m in monolayers], k.size))
        omega = omega.reshape(n_sets, k.size, -1)
        if return_modes:
            return omega, modes.reshape(n_sets, k.size, -1, 5)
        return omega
    parts = [solve_batch(m, k, model, {name: v[i:i + 1] for name, v in arrays.items()},
                         verify=verify, return_modes=True, leaky=leaky)
             for i, m in enumerate(monolayers)]
    n_max = max(part[0].shape[-1] for part in parts)
    dtype = complex if any(np.iscomplexobj(part[0]) for part in parts) else float
    omega = np.full((n_sets, k.size, n_max), np.nan, dtype=dtype)
    modes = np.full((n_sets, k.size, n_max, 5), np.nan, dtype=dtype)
    for i, (om, md) in enumerate(parts):
        omega[i, :, :om.shape[-1]] = om[0]
        modes[i, :, :om.shape[-1]] = md[0]
    return (omega, modes) if return_modes else omega


def _poles_only(monolayer: Monolayer, model: str) -> bool:
    """Whether every branch of `model` on `monolayer` is a pole of the leaky solve on the
    bare half-space: an elastic rung, lossy contacts (the bound modes are then poles of the
    proper sheet), no spread, no films."""
    return (model in LADDER and LADDER[model][0] == "elastic" and monolayer_loss(monolayer) > 0
            and not monolayer.has_spread and not monolayer.layers)


def follow_batch(monolayers, k, model: str, springs: dict, guess):
    """The branches `guess` of parameter sets at nearby wavenumbers followed to `k`, with
    no contour: `models.leaky.followed_poles` for every set at once (set i on
    ``monolayers[i]``, which may differ in the substrate's material).

    For a branch's continuation under a small step (the group velocity's forward
    difference): each pole refined from its guess, none proved complete. None where it
    does not answer: not every branch a pole of the leaky solve (an elastic rung on lossy
    contacts, bare half-space, no spread), or any pole in doubt (`followed_poles`); the
    caller then solves (`solve_batch`, `solve_batch_substrates`), whose count proves the
    roots.

    Parameters
    ----------
    monolayers : sequence of Monolayer, length n_sets
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m).
    model : str
    springs : dict
        Arrays of shape (n_sets,) (N/m), as for `solve_batch`.
    guess : ndarray, shape (n_sets, n_k, m), complex
        The branches (rad/s) near those sought, NaN-padded.

    Returns
    -------
    omega : ndarray, shape (n_sets, n_k, m), complex, or None
    """
    monolayers = list(monolayers)
    first = monolayers[0]
    if not _poles_only(first, model):
        return None
    if any(replace(m, substrate=first.substrate) != first for m in monolayers[1:]):
        raise ValueError("`monolayers` must differ in the substrate's material only")
    k = check_wavenumbers(k)
    n_sets = len(monolayers)
    guess = np.asarray(guess)
    if guess.shape[:2] != (n_sets, k.size):
        raise ValueError(f"`guess` must have shape ({n_sets}, {k.size}, m), got {guess.shape}")
    rows = {name: np.repeat(np.broadcast_to(np.atleast_1d(np.asarray(v, float)), (n_sets,)),
                            k.size) for name, v in springs.items()}
    k_rows = np.tile(k, n_sets)
    block = sphere_block(first, k_rows, LADDER[model][1], rows)
    same = all(m.substrate == first.substrate for m in monolayers[1:])
    substrates = None if same else RowSubstrates.of([m.substrate for m in monolayers], k.size)
    omega = followed_poles(first, k_rows, block, guess.reshape(n_sets * k.size, -1),
                           substrates=substrates)
    return None if omega is None else omega.reshape(guess.shape)


def _batch_warm_start(warm_start, n_sets: int, n_k: int):
    """`warm_start` of `solve_batch` as a float array (n_sets, n_k, m), or None."""
    if warm_start is None:
        return None
    guess = np.asarray(warm_start)
    if guess.ndim == 2:
        guess = np.broadcast_to(guess, (n_sets,) + guess.shape)
    if guess.ndim != 3 or guess.shape[:2] != (n_sets, n_k):
        raise ValueError(f"`warm_start` must have shape ({n_sets}, {n_k}, m) or ({n_k}, m), "
                         f"got {np.shape(warm_start)}")
    if np.iscomplexobj(guess):
        guess = np.where(guess.imag == 0, guess.real, np.nan)   # leaky poles: no guess
    return np.asarray(guess, dtype=float)


def _bound_once(monolayer: Monolayer, model: str) -> bool:
    """Whether a masked leaky batch can solve the bound branches once at every wavenumber:
    an elastic rung with lossless contacts (with a loss factor the bound modes are complex
    poles of the leaky solve; the stitched model selects among them)."""
    return (model in LADDER and LADDER[model][0] == "elastic"
            and not monolayer_loss(monolayer) > 0 and not monolayer.has_spread)


def _solve_batch_bound_once(monolayer, k, model, springs, arrays, n_sets, mask, verify,
                            return_modes, guess=None):
    """`solve_batch` with a leaky mask: the bound branches at every wavenumber in one
    solve, the leaky poles at the masked ones merged in (`models.leaky.leaky_branches` with
    `bound`): the branches of the two solves `solve_batch` would otherwise make (leaky where
    masked, bound elsewhere), with one bound solve's fixed cost instead of two."""
    omega_b, modes_b = solve_batch(monolayer, k, model, springs, verify=verify,
                                   return_modes=True, leaky=False, warm_start=guess)
    n_b = omega_b.shape[-1]
    n_m = int(mask.sum())
    rows = {name: np.repeat(np.broadcast_to(v, (n_sets,)), n_m) for name, v in arrays.items()}
    k_m = np.tile(k[mask], n_sets)
    block = sphere_block(monolayer, k_m, LADDER[model][1], rows)
    bound = (omega_b[:, mask].reshape(-1, n_b).astype(complex),
             modes_b[:, mask].reshape(-1, n_b, 5).astype(complex))
    omega_m, modes_m = leaky_branches(monolayer, k_m, block, verify=verify, bound=bound)
    n_max = max(n_b, omega_m.shape[-1])
    omega = np.full((n_sets, k.size, n_max), np.nan + 0j)
    modes = np.full((n_sets, k.size, n_max, 5), np.nan + 0j)
    omega[:, ~mask, :n_b] = omega_b[:, ~mask]
    modes[:, ~mask, :n_b] = modes_b[:, ~mask]
    omega[:, mask, :omega_m.shape[-1]] = omega_m.reshape(n_sets, n_m, -1)
    modes[:, mask, :omega_m.shape[-1]] = modes_m.reshape(n_sets, n_m, -1, 5)
    return (omega, modes) if return_modes else omega


def branches(monolayer: Monolayer, k, model: str = "elastic-full", *, leaky: bool = False,
             **options) -> np.ndarray:
    """Frequencies (Hz) of every branch, shape (len(k), n_max), ascending, NaN-padded.

    With `leaky` (elastic models, `solve`): complex, Re the line frequency, Im >= 0 its half
    width at half maximum (Hz), 0 for bound branches; `options` go to `solve`.
    """
    return solve(monolayer, k, model, leaky=leaky, **options).f_Hz
